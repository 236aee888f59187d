"""What the VM scenes' check scripts share: check() prints ok/FAIL and keeps the failures,
load() reads a JSON file (a failed check when it cannot), finish() prints the count and gives
the exit status."""
import json
from pathlib import Path

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def load(p):
    try:
        return json.loads(Path(p).read_text())
    except (OSError, ValueError) as e:
        check(False, f"{p}: readable JSON ({e})")
        return None


def finish(what):
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    print(f"all {what} checks passed")
    return 0
