import os

import matplotlib

matplotlib.use("Agg")

# Keep Rust panic reports short in test logs (the tests provoke one on purpose).
os.environ.setdefault("RUST_BACKTRACE", "0")
