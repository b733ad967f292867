#!/usr/bin/env bash
# make docker-test: build the image from docker/Dockerfile and run `make test` in it (the full suite, as CI runs it).
# Where no Docker engine is reachable (no daemon, no access to its socket, no client) it says so and exits 0:
# skipped, not failed. DOCKER_IMAGE names the image (default agri-uav); DOCKER_BASE its base image (the Dockerfile's
# BASE, default debian:bookworm; docker/local_base.sh makes one where Docker Hub cannot be reached).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
image="${DOCKER_IMAGE:-agri-uav}"
if ! why="$(docker info 2>&1 >/dev/null)"; then
  echo "docker-test: no Docker engine reachable (docker info failed): skipped"
  first="$(grep -m1 -v '^\s*$' <<<"$why" || true)"
  [ -n "$first" ] && echo "docker-test: docker info said: $first"
  exit 0
fi
build_args=()
[ -n "${DOCKER_BASE:-}" ] && build_args+=(--build-arg "BASE=$DOCKER_BASE")
echo "docker-test: building $image from docker/Dockerfile${DOCKER_BASE:+ on $DOCKER_BASE}"
docker build "${build_args[@]}" -f docker/Dockerfile -t "$image" .
echo "docker-test: make test in $image"
docker run --rm "$image" make test
