#!/bin/sh
# tests/notebook/run.sh BUILD_DIR: executes client/examples/pendulum.ipynb
# headless (jupyter nbconvert --execute, Debian's packages) against a live
# daemon on a free loopback port with a temporary SQLite file, so the
# example can never rot. The executed copy is kept in tests/artifacts/.
# Prints "N passed, N failed" last.
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
sh "$root/tools/deps.sh" jupyter-nbconvert python3-ipykernel python3-matplotlib python3-numpy || exit 1
mkdir -p "$root/tests/artifacts"
out="$root/tests/artifacts/pendulum.executed.ipynb"
rm -f "$out"
# MPLBACKEND: headless; JUPYTER_PLATFORM_DIRS: no warning about migrating paths.
PYDEVD_DISABLE_FILE_VALIDATION=1 MPLBACKEND=module://matplotlib_inline.backend_inline JUPYTER_PLATFORM_DIRS=1 \
/usr/bin/python3 "$root/tests/pyclient/daemon.py" "$build" -- \
    jupyter nbconvert --to notebook --execute --ExecutePreprocessor.timeout=120 \
        --output-dir "$root/tests/artifacts" --output pendulum.executed.ipynb \
        "$root/client/examples/pendulum.ipynb"
rc=$?
exec /usr/bin/python3 - "$out" "$rc" <<'PY'
import json, sys
path, rc = sys.argv[1], int(sys.argv[2])
passed = failed = 0
def check(name, ok, detail=""):
    global passed, failed
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else "  " + str(detail)))
    passed, failed = passed + bool(ok), failed + (not ok)
check("jupyter nbconvert --execute exits 0", rc == 0, rc)
try:
    nb = json.load(open(path))
except (OSError, ValueError) as e:
    nb = {"cells": []}
    check("executed notebook written", False, e)
code = [c for c in nb["cells"] if c["cell_type"] == "code"]
outs = [o for c in code for o in c.get("outputs", [])]
check("every code cell ran", code and all(c.get("execution_count") for c in code), len(code))
check("no cell raised", not [o for o in outs if o.get("output_type") == "error"])
images = sum("image/png" in o.get("data", {}) for o in outs)
check("figures drawn (time series, energy, losses, PINN vs RK45, phase portraits)", images >= 5, images)
text = "".join("".join(o.get("text", "")) for o in outs if o.get("output_type") == "stream")
check("five cases simulated", all("case%d" % i in text for i in range(1, 6)), text[:300])
check("the model succeeded", "succeeded after" in text, text[-500:])
check("the error example names its fields", "Unprocessable Content (422)" in text and "t_span" in text, text[-500:])
print("%d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
PY
