# Debian bookworm image running the same setup script as the README (tools/setup.sh via make setup).
FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update && apt-get install -y --no-install-recommends make sudo ca-certificates git \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /workspace
COPY . /workspace
# Installs the Debian ROS packages, the venv (torch==2.13.0 CPU first) and builds catkin_ws.
RUN make setup
# x11vnc lets you watch rviz / the PyBullet GUI running on the container's virtual display: docker/with_vnc.sh runs
# it with a password ($VNC_PASSWORD, or one it generates and prints). Publish the port on the host's loopback only:
# docker run -p 127.0.0.1:5900:5900 ... (see docker/README.md).
RUN apt-get update && apt-get install -y --no-install-recommends x11vnc && rm -rf /var/lib/apt/lists/*
EXPOSE 5900
CMD ["make", "demo"]
