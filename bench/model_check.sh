#!/usr/bin/env bash
# Check time of a generated 1,001-component model (criterion, crates/easc-model/benches/check.rs).
# Target: < 100 ms per check. Usage: bench/model_check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -p easc-model --bench check -- model_check
