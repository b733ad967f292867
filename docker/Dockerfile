# Debian bookworm image running the same setup script as the README (tools/setup.sh via make setup).
# Dependency layers first, the source last: editing a source file rebuilds only the last two layers (COPY . and the
# catkin build), never the Debian packages or the venv with torch.
# BASE: Debian bookworm from Docker Hub, or, where Docker Hub cannot be reached, one made from the host's own Debian
# mirror, CA certificates and pip configuration by docker/local_base.sh (docker/README.md).
ARG BASE=debian:bookworm
FROM ${BASE}
ENV DEBIAN_FRONTEND=noninteractive PIP_NO_CACHE_DIR=1
# pip's index for torch and the requirements: PyPI's torch 2.13.0 is a CUDA build of several GB; an index with the
# CPU build (PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu) or a base image whose pip configuration finds
# a CPU wheel on disk (docker/local_base.sh) gives the 180 MB one.
ARG PIP_EXTRA_INDEX_URL=
ENV PIP_EXTRA_INDEX_URL=${PIP_EXTRA_INDEX_URL}
# x11vnc lets you watch rviz / the PyBullet GUI running on the container's virtual display: docker/with_vnc.sh runs
# it with a password ($VNC_PASSWORD, or one it generates and prints). Publish the port on the host's loopback only:
# docker run -p 127.0.0.1:5900:5900 ... (see docker/README.md).
RUN apt-get update && apt-get install -y --no-install-recommends make sudo ca-certificates git x11vnc \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /workspace
# Only what `tools/setup.sh --deps` reads: the Debian package list and the pinned Python requirements.
COPY requirements.txt /workspace/
COPY tools/setup.sh tools/check_os.sh tools/debian-packages.txt /workspace/tools/
# The Debian ROS packages and the venv (torch==2.13.0 CPU first, then requirements.txt).
RUN bash tools/setup.sh --deps && rm -rf /var/lib/apt/lists/*
# The source (.dockerignore keeps the host's venv, build spaces, runs/ and .git out), then the catkin build:
# make setup finds the packages and the venv in place and only builds.
COPY . /workspace
RUN make setup
EXPOSE 5900
CMD ["make", "demo"]
