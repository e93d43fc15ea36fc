"""What the project's Python test scripts share (ctest runs them with Debian's /usr/bin/python3): one line a
check, the data rows of TUM-style text files, and the exit status ctest reads (0 passed, 1 failed, 77 skipped).

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
    from script_checks import check, finish
"""
import sys

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def skip(why):
    print("skip: " + why)
    sys.exit(77)


def finish():
    print("FAILED: " + "; ".join(failures) if failures else "all passed")
    sys.exit(1 if failures else 0)


def data_rows(path):
    """The whitespace-separated fields of every line that is neither blank nor a '#' comment."""
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]
