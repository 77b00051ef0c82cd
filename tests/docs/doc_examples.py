"""Runs the examples of a Markdown document against a real evod and compares their output.

An example is an indented block whose lines starting with `$ ` are commands; the lines after a
command, up to the next one, are its output. The commands run in document order, from a clean
state directory and an empty working directory, in bash with the build's binaries first on PATH,
EVO_SERVER naming the test's evod and REPO the source tree. A document says what a reader need
not see in HTML comments of its own line:

    <!-- doc-test: COMMAND -->   runs COMMAND here (its output is not compared; it must exit 0)
    <!-- doc-test: skip -->      the next block is not run (a server that runs until Ctrl-C)

Output is compared line by line after masking what differs between runs of the same job on any
machine: clock times, durations, rates, ETAs, thread counts, the server's port, and the timing
columns of history tables and CSV. A line `...` stands for any number of lines, and `…` in a line
for any text.

    doc_examples.py DOC BIN_DIR EVOD   exit 0 when every example prints what the document shows
    doc_examples.py --print DOC BIN_DIR EVOD   prints each command's output instead
"""

import os
import re
import select
import subprocess
import sys
import tempfile

COMMENT = re.compile(r"^<!-- doc-test: (.*) -->$")

# (pattern, replacement) applied to every line, in order
MASKS = [
    (re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d"), "<time>"),
    (re.compile(r"\b(\d+h)?(\d+m)?\d+(\.\d+)?s\b"), "<duration>"),
    (re.compile(r"\b\d+(\.\d+)? (s|ms)\b"), "<duration>"),
    (re.compile(r"\b\d+(\.\d+)? gen/s"), "<rate>"),
    (re.compile(r"ETA (\d+:\d\d(:\d\d)?|--:--)"), "ETA <eta>"),
    (re.compile(r"host, \d+ threads?"), "host, <n> threads"),
    (re.compile(r"worker threads: +\d+"), "worker threads: <n>"),
    (re.compile(r"127\.0\.0\.1:\d+"), "<address>"),
]

TABLE_TIMING_COLUMNS = ["elapsed", "es s", "eval s"]
CSV_TIMING_COLUMNS = {"elapsed_seconds", "es_seconds", "evaluation_seconds", "physics_seconds", "controller_seconds"}


def examples(doc):
    """The document's steps in order: ("run", command, expected lines) or ("hidden", command)."""
    steps = []
    lines = open(doc, encoding="utf-8").read().split("\n")
    skip_next = False
    i = 0
    while i < len(lines):
        m = COMMENT.match(lines[i].strip())
        if m:
            if m.group(1) == "skip":
                skip_next = True
            else:
                steps.append(("hidden", m.group(1), []))
            i += 1
            continue
        if not lines[i].startswith("    "):
            i += 1
            continue
        block = []
        while i < len(lines) and (lines[i].startswith("    ") or lines[i] == ""):
            block.append(lines[i][4:])
            i += 1
        while block and block[-1] == "":
            block.pop()
        if skip_next:
            skip_next = False
            continue
        command = None
        for line in block:
            if line.startswith("$ "):
                command = ("run", line[2:], [])
                steps.append(command)
            elif command is not None:
                command[2].append(line)
    return steps


def timing_spans(header):
    """Character spans [start, end) of a history table's timing columns (right-aligned under their names)."""
    spans = []
    for name in TABLE_TIMING_COLUMNS:
        at = header.find("  " + name)
        if at >= 0:
            spans.append((len(header[:at].rstrip()), at + 2 + len(name)))
    return spans


def masked(lines):
    out = []
    spans = []
    csv_columns = set()
    for line in lines:
        line = line.rstrip()
        if "  elapsed" in line and "es s" in line:
            spans = timing_spans(line)
        elif spans and line.strip() and line.strip()[0].isdigit():
            for start, end in spans:
                line = line[:start] + " " * max(0, min(end, len(line)) - start) + line[end:]
        if "elapsed_seconds" in line and "," in line:
            names = line.split(",")
            csv_columns = {k for k, n in enumerate(names) if n in CSV_TIMING_COLUMNS}
        elif csv_columns and "," in line and line[0].isdigit():
            fields = line.split(",")
            line = ",".join("<t>" if k in csv_columns else f for k, f in enumerate(fields))
        for pattern, replacement in MASKS:
            line = pattern.sub(replacement, line)
        out.append(line.rstrip())
    return out


def line_matches(expected, actual):
    if "…" not in expected:
        return expected == actual
    pattern = ".*?".join(re.escape(part) for part in expected.split("…"))
    return re.fullmatch(pattern, actual) is not None


def matches(expected, actual):
    """Whether the actual lines match the expected ones, where a line `...` matches any number of lines."""
    if not expected:
        return not actual
    if expected[0] == "...":
        return any(matches(expected[1:], actual[k:]) for k in range(len(actual) + 1))
    return bool(actual) and line_matches(expected[0], actual[0]) and matches(expected[1:], actual[1:])


def start_evod(evod, state_dir):
    log = open(state_dir + ".log", "ab")
    process = subprocess.Popen([evod, "--listen", "127.0.0.1:0", "--state-dir", state_dir, "--worker-threads", "2"],
                               stdout=subprocess.PIPE, stderr=log)
    ready, _, _ = select.select([process.stdout], [], [], 30)
    line = process.stdout.readline().decode() if ready else ""
    process.stdout.close()
    prefix = "evod: listening on "
    if not line.startswith(prefix):
        process.kill()
        sys.exit("doc_examples: evod did not start: " + line)
    return process, line[len(prefix):].strip()


def main(argv):
    printing = argv[:1] == ["--print"]
    if printing:
        argv = argv[1:]
    if len(argv) != 3:
        sys.exit(__doc__)
    doc, bin_dir, evod = (os.path.abspath(a) for a in argv)
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    passed = failed = 0
    with tempfile.TemporaryDirectory(prefix="doc-examples-") as work:
        process, address = start_evod(evod, os.path.join(work, "state"))
        env = dict(os.environ, PATH=bin_dir + os.pathsep + os.environ.get("PATH", ""), EVO_SERVER=address, REPO=repo,
                   COLUMNS="200")
        cwd = os.path.join(work, "cwd")
        os.mkdir(cwd)
        try:
            for kind, command, expected in examples(doc):
                run = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=600)
                output = run.stdout.decode(errors="replace").rstrip("\n")
                actual = output.split("\n") if output else []
                if kind == "hidden":
                    if run.returncode != 0:
                        print(f"FAILED (exit {run.returncode}): {command}\n{output}")
                        failed += 1
                    continue
                if printing:
                    print(f"$ {command}\n{output}\n")
                elif matches(masked(expected), masked(actual)):
                    print(f"ok: {command}")
                    passed += 1
                else:
                    failed += 1
                    print(f"FAILED: {command}\n--- the document shows\n" + "\n".join(expected) +
                          "\n--- it printed\n" + "\n".join(actual))
        finally:
            process.terminate()
            process.wait(timeout=60)
    print(f"{os.path.basename(doc)}: {passed} passed, {failed} failed")
    return 1 if failed or not (passed or printing) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
