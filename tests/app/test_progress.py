"""The progress bar and the log lines share a terminal without colliding (issue 18): `cnnslam run` on a
pseudo-terminal with debug logging (many log lines while the bar is shown), the output replayed as a terminal
shows it (carriage return, erase to the end of the line); every log line must start a line of its own and no
line may hold the bar and a log message at once.

  /usr/bin/python3 tests/app/test_progress.py BUILD_DIR
Exit 0 on success, 1 on a failure.
"""
import os
import pty
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from script_checks import check, finish  # noqa: E402

BUILD = sys.argv[1]
CLI = os.path.join(BUILD, "app", "cnnslam")


def screen_lines(data):
    """The lines a terminal shows for `data`: '\\r' returns to the start, ESC[K erases to the end of the line."""
    lines, line, col = [], [], 0
    i = 0
    while i < len(data):
        c = data[i]
        if data.startswith("\x1b[K", i):
            del line[col:]
            i += 3
            continue
        m = re.match(r"\x1b\[[0-9;]*m", data[i:])  # colours: not shown as text
        if m:
            i += len(m.group(0))
            continue
        if c == "\r":
            col = 0
        elif c == "\n":
            lines.append("".join(line))
            line, col = [], 0
        else:
            if col < len(line):
                line[col] = c
            else:
                line.append(c)
            col += 1
        i += 1
    if line:
        lines.append("".join(line))
    return lines


with tempfile.TemporaryDirectory() as tmp:
    data = os.path.join(tmp, "syn")
    subprocess.run([CLI, "synth", "--quiet", "--frames", "120", "--width", "320", "--height", "240", "--seed", "2",
                    "--out", data], check=True, stdout=subprocess.DEVNULL)
    pid, fd = pty.fork()
    if pid == 0:
        os.execv(CLI, [CLI, "run", "--log-level", "debug", "--sequential", "--depth-source", "simulated",
                       "--dataset", data, "--out", os.path.join(tmp, "out")])
    chunks = []
    while True:
        try:
            chunk = os.read(fd, 65536)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    check(os.WEXITSTATUS(status) == 0, "the run on a terminal ends well (exit %d)" % os.WEXITSTATUS(status))
    raw = b"".join(chunks).decode("utf-8", "replace").replace("\r\n", "\n")
    lines = screen_lines(raw)
    bar = re.compile(r"\d+/\d+\s+[\d.]+ fps\s+kf \d+\s+lost \d+")
    log = re.compile(r"\[(trace|debug|info|warning|error)\]")
    bars = [l for l in lines if bar.search(l)]
    logs = [l for l in lines if log.search(l)]
    check(len(bars) >= 1, "the progress bar was shown (%d lines)" % len(bars))
    check(len(logs) >= 5, "log lines were printed while it ran (%d)" % len(logs))
    both = [l for l in lines if bar.search(l) and log.search(l)]
    check(not both, "no line holds the bar and a log message at once%s" % (": " + repr(both[0]) if both else ""))
    late = [l for l in logs if not l.startswith("[20")]
    check(not late, "every log line starts a line of its own%s" % (": " + repr(late[0]) if late else ""))
    # The bar's last state stays on screen as one line of its own.
    check(bool(bars) and "120/120" in bars[-1], "the bar's last state is shown (%s)" % (bars[-1] if bars else "none"))
finish()
