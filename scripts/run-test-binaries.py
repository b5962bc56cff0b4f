"""Run chosen test binaries of a `cargo build --message-format json` build, as `cargo test` runs
them (from the package's folder), without resolving features again.

Usage: python3 scripts/run-test-binaries.py <build.json> <package>[:<test target>] ...
  A bare package runs all its test binaries (unit tests and tests/*.rs); package:target only
  that one. Exits non-zero when a binary fails, or when a selection matches no test binary.
"""

import json
import subprocess
import sys
from pathlib import Path


def main() -> int:
    build, selections = Path(sys.argv[1]), sys.argv[2:]
    if not selections:
        print(__doc__, file=sys.stderr)
        return 2
    wanted = [s.partition(":")[::2] for s in selections]
    runs, matched = [], set()
    for line in build.read_text().splitlines():
        msg = json.loads(line)
        if msg.get("reason") != "compiler-artifact" or not msg["profile"]["test"]:
            continue
        if not msg.get("executable"):
            continue
        package = Path(msg["manifest_path"]).parent
        for pkg, target in wanted:
            if package.name == pkg and target in ("", msg["target"]["name"]):
                matched.add((pkg, target))
                runs.append((package, msg["target"]["name"], msg["executable"]))
    missing = [f"{p}:{t}" if t else p for p, t in wanted if (p, t) not in matched]
    if missing:
        print(f"no test binary for {', '.join(missing)} in {build}", file=sys.stderr)
        return 1
    failed = []
    for package, name, exe in runs:
        print(f"     Running {name} ({exe}) in {package}", flush=True)
        if subprocess.run([exe], cwd=package).returncode != 0:
            failed.append(f"{package.name}:{name}")
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
