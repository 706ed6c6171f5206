#!/usr/bin/env bash
# Debian packages: headless MuJoCo rendering (EGL, with OSMesa as the fallback) and libode for the
# ODE engine (docs/reference.md §11.2; Debian's libode8 0.16.2 is double precision, as ode-python
# expects). Installs only what is missing, and only where apt-get can run as root.
set -u
need=()
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libode-dev; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
  echo "missing ${need[*]} (install them with apt-get to enable rendering and the ODE engine)"
  exit 1
fi
apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
