"""What the arm tests share: the `easc` command built with the cargo feature `mujoco`
(EASC_ARM_BIN; scripts/test-all.sh builds it) and easc-mujoco's example binary, run as
docs/arm.md shows it. Both need `eval "$(bash scripts/setup-mujoco.sh)"`.
"""

import os
import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
BIN = os.environ.get("EASC_ARM_BIN")

# docs/arm.md's command: the workspace resolution with the arm feature, so that cargo reuses
# the featured workspace build of scripts/test-all.sh instead of resolving easc-mujoco alone
EXAMPLE = ["cargo", "run", "-q", "--release", "--features", "easc-mujoco/mujoco", "--example", "arm", "--"]


def easc(*args, timeout=300):
    """Run the arm-featured easc; any exit but 0, 1 or 2 (a panic, an abort) fails the test."""
    assert BIN, "EASC_ARM_BIN must name an easc built with --features mujoco"
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    out = p.stdout + p.stderr
    assert p.returncode in (0, 1, 2), f"exit {p.returncode}:\n{out[-3000:]}"
    assert "panicked" not in out
    return p


def example(*args, timeout=600):
    """Run easc-mujoco's example binary `arm` with the given arguments, from the project root."""
    return subprocess.run([*EXAMPLE, *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
