#!/usr/bin/env bash
# make docker-test: build the image from docker/Dockerfile and run `make test` in it (the full suite, as CI runs it).
# Where no Docker engine is reachable (no daemon, no access to its socket, no client) it says so and exits 0:
# skipped, not failed. DOCKER_IMAGE names the image (default agri-uav).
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
echo "docker-test: building $image from docker/Dockerfile"
docker build -f docker/Dockerfile -t "$image" .
echo "docker-test: make test in $image"
docker run --rm "$image" make test
