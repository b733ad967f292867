#!/usr/bin/env bash
# The Dockerfile's base image where Docker Hub cannot be reached: Debian bookworm (minbase) bootstrapped from this
# machine's own Debian mirror, with what this machine needs to reach its package registries from inside a container:
# its apt sources and settings, its extra CA certificates (a proxy that re-signs TLS), its pip configuration and the
# local wheel folders that configuration names (find-links). Nothing else of the host goes in.
#   docker/local_base.sh [TAG]     (default agri-uav-base:bookworm; needs root and debootstrap)
#   make docker-test DOCKER_BASE=agri-uav-base:bookworm
set -euo pipefail
tag="${1:-agri-uav-base:bookworm}"
command -v debootstrap >/dev/null || { echo "local_base: debootstrap is missing (apt-get install debootstrap)" >&2; exit 2; }
mirror="$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/*.sources 2>/dev/null || true)"
[ -n "$mirror" ] || mirror="$(awk '/^deb / {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)"
[ -n "$mirror" ] || { echo "local_base: no Debian mirror found in /etc/apt/sources.list*" >&2; exit 2; }
work="$(mktemp -d /tmp/agri-uav-base.XXXXXX)"
trap 'rm -rf "$work"' EXIT
root="$work/rootfs"
echo "local_base: debootstrap bookworm from $mirror"
debootstrap --variant=minbase bookworm "$root" "$mirror" > "$work/debootstrap.log" || {
  tail -20 "$work/debootstrap.log" >&2; exit 1; }
# apt: the host's sources (security and updates included) and its settings that the bootstrap does not have
rm -f "$root/etc/apt/sources.list"
cp -a /etc/apt/sources.list.d/. "$root/etc/apt/sources.list.d/"
[ -f /etc/apt/sources.list ] && cp /etc/apt/sources.list "$root/etc/apt/"
for f in /etc/apt/apt.conf.d/*; do [ -e "$root/etc/apt/apt.conf.d/${f##*/}" ] || cp "$f" "$root/etc/apt/apt.conf.d/"; done
rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/archives/*.deb
# CA certificates: the image's first `apt-get install ca-certificates` adds them to its trust store
mkdir -p "$root/usr/local/share/ca-certificates"
cp -a /usr/local/share/ca-certificates/. "$root/usr/local/share/ca-certificates/"
# pip: its configuration files, and the wheel folders its configuration or environment names (find-links), which the
# image's PIP_FIND_LINKS then names
for f in /etc/pip.conf /etc/xdg/pip; do [ -e "$f" ] && mkdir -p "$root$(dirname "$f")" && cp -a "$f" "$root$f"; done
links="$(/usr/bin/python3 -m pip config list 2>/dev/null | sed -n "s/^.*find-links='\(.*\)'$/\1/p" | xargs -n1 | sort -u)"
kept=()
for d in $links; do
  [ -d "$d" ] || continue
  mkdir -p "$root$d" && cp -a "$d/." "$root$d/" && kept+=("$d")
  echo "local_base: wheels from $d: $(ls "$d" | tr '\n' ' ')"
done
echo "local_base: importing $tag"
tar -C "$root" -c . | docker import -c 'CMD ["bash"]' -c "ENV PIP_FIND_LINKS=${kept[*]:-}" - "$tag" >/dev/null
docker image ls "$tag"
