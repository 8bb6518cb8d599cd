#!/usr/bin/env python3
"""Sorts what a libFuzzer run found into our bugs and third-party reports (scripts/fuzz).

    triage.py --harness EXE --log LOG --artifacts DIR --source REPO

Prints the run's numbers (executions, coverage, corpus) from LOG, then re-runs the harness on
every artifact libFuzzer left in DIR (crash-*, leak-*, timeout-*, oom-*; slow-unit-* are
ignored) and reads the sanitizer's report: the first stack frame that is not the sanitizer
runtime, libFuzzer, the C or C++ runtime decides whose it is. Code compiled into the harness is
ours: our sources and the header code they instantiate (a frame with a source line; Debian's
libraries carry none), and every UBSan report, since only our objects are instrumented. A frame
inside a shared library (libdraco.so) is third-party. Exits 1 when any reproduced report is ours,
0 otherwise (third-party and unreproduced reports are listed).
"""
import argparse
import os
import re
import subprocess
import sys

FRAME = re.compile(r"^\s*#(\d+) 0x[0-9a-f]+ in (.*?) (\S+)$")
FRAME_MODULE = re.compile(r"^\s*#(\d+) 0x[0-9a-f]+ +\((\S+)\)$")
UBSAN = re.compile(r"^(\S+?):\d+:\d+: runtime error: (.*)$")
RUNTIME_FUNCTIONS = ("__asan", "__ubsan", "__sanitizer", "__interceptor", "__lsan", "fuzzer::", "operator new",
                     "operator delete", "malloc", "calloc", "realloc", "free", "__libc", "_start", "main",
                     "LLVMFuzzerTestOneInput")
RUNTIME_PATHS = ("compiler-rt", "/usr/include/c++/", "libstdc++", "libc.so", "libc++", "/libclang_rt",
                 "llvm-14/lib/clang", "ld-linux")


def kind_of(report):
    for key, name in (("LeakSanitizer", "leak"), ("AddressSanitizer", "memory error"), ("runtime error:", "UBSan"),
                      ("libFuzzer: timeout", "timeout"), ("libFuzzer: out-of-memory", "out of memory"),
                      ("deadly signal", "crash")):
        if key in report:
            return name
    return None


def owner(report):
    """(ours?, 'where') from the first frame that is neither runtime nor the harness driver."""
    for line in report.splitlines():
        m = UBSAN.match(line)
        if m:
            return True, f"{m.group(1)}: {m.group(2)}"
    for line in report.splitlines():
        m = FRAME.match(line)
        if m:
            function, where = m.group(2), m.group(3)
        else:
            m = FRAME_MODULE.match(line)
            if not m:
                continue
            function, where = "", m.group(2)
        if function.startswith(RUNTIME_FUNCTIONS) or any(p in where for p in RUNTIME_PATHS):
            continue
        compiled_in = re.search(r":\d+(:\d+)?$", where) is not None  # a source line: built by us
        in_library = re.search(r"\.so(\.\d+)*\+0x", where) is not None
        return compiled_in or not in_library, f"{function} {where}".strip()
    return False, "no stack frame"


def numbers(log):
    """The last status line of the run ('#N ... exec/s ...'), libFuzzer's final stats, and the
    executions summed over every job whose log is in LOG."""
    status, stats, executed = "", [], 0
    for line in log.splitlines():
        if re.match(r"^#\d+", line):
            status = line.strip()
        if line.startswith("stat::") or line.startswith("Done "):
            stats.append(line.strip())
        m = re.match(r"^stat::number_of_executed_units:\s+(\d+)", line)
        if m:
            executed += int(m.group(1))
    return status, stats, executed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--harness", required=True)
    ap.add_argument("--log", required=True)
    ap.add_argument("--artifacts", required=True)
    ap.add_argument("--source", required=True, help="the checkout (for messages)")
    args = ap.parse_args()
    name = os.path.basename(args.harness)
    with open(args.log, errors="replace") as f:
        log = f.read()
    status, stats, executed = numbers(log)
    print(f"  {name}: {status or 'no status line (see ' + args.log + ')'}")
    for s in stats:
        print(f"    {s}")
    if executed:
        print(f"    executions, all jobs: {executed}")

    ours, theirs, unreproduced = [], [], []
    artifacts = sorted(a for a in os.listdir(args.artifacts)
                       if a.split("-")[0] in ("crash", "leak", "timeout", "oom") and not a.endswith(".log"))
    for a in artifacts:
        path = os.path.join(args.artifacts, a)
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1",
                   UBSAN_OPTIONS="print_stacktrace=1")
        try:
            run = subprocess.run([args.harness, path, "-timeout=20", "-rss_limit_mb=2048"], capture_output=True,
                                 text=True, errors="replace", env=env, timeout=120)
            report = run.stdout + run.stderr
            failed = run.returncode != 0
        except subprocess.TimeoutExpired:
            report, failed = "libFuzzer: timeout (harness ran over 120 s)", True
        kind = kind_of(report) if failed else None
        if kind is None:
            unreproduced.append(a)
            continue
        mine, where = owner(report)
        (ours if mine else theirs).append(f"{a}: {kind} at {where}")
    for title, items in (("OURS (fails the run)", ours), ("third-party (listed, not failed)", theirs),
                         ("did not reproduce (listed)", unreproduced)):
        if items:
            print(f"    {title}:")
            for i in items:
                print(f"      {i}")
    if not artifacts:
        print("    no crash, leak, timeout or out-of-memory")
    if ours:
        print(f"  {name}: FAILED: {len(ours)} report(s) in our code; keep each input in tests/fuzz/regressions/")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
