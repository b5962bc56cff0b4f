#!/usr/bin/env bash
# Install what the MuJoCo arm (crates/easc-mujoco, issue 11) needs into a Python venv and print
# the environment it needs, as shell `export` lines:
#   eval "$(bash scripts/setup-mujoco.sh)"
# Installs (PyPI): mujoco 3.17.0 (ships libmujoco.so.3.17.0, the library mujoco-rs 7.0.0 links
# to), example-robot-data 6.0.0 (the published Panda/UR5 URDFs), pin 4.1.0 (Pinocchio, the
# independent reference of the cross-check), numpy and pytest.
# The venv is $EASC_ARM_VENV (default /tmp/arm-venv). Progress goes to stderr, exports to stdout.
set -euo pipefail
venv="${EASC_ARM_VENV:-/tmp/arm-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" >&2
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check \
  "mujoco==3.17.0" "example-robot-data==6.0.0" "pin==4.1.0" "numpy>=1.24" "pytest>=7" >&2
site="$("$venv/bin/python" -c 'import mujoco, os; print(os.path.dirname(mujoco.__file__))')"
lib="$site/libmujoco.so.3.17.0"
if [ ! -f "$lib" ]; then
  echo "setup-mujoco: $lib not found (the mujoco wheel is expected to ship it)" >&2
  exit 1
fi
linkdir="$venv/mujoco-lib"
mkdir -p "$linkdir"
ln -sf "$lib" "$linkdir/libmujoco.so"
ln -sf "$lib" "$linkdir/libmujoco.so.3.17.0"
erd="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix/share/example-robot-data/robots"
if [ ! -f "$erd/panda_description/urdf/panda.urdf" ]; then
  echo "setup-mujoco: example-robot-data's robots/ not found at $erd" >&2
  exit 1
fi
echo "export MUJOCO_DYNAMIC_LINK_DIR=$linkdir"
echo "export LD_LIBRARY_PATH=$linkdir\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
echo "export EASC_ARM_PYTHON=$venv/bin/python"
echo "export EASC_ROBOT_DATA=$erd"
