#!/usr/bin/env python3
"""Runs a command that needs real data from ../shared.

`require_data.py --require PATH [--require PATH...] -- CMD...`: when a PATH is missing, exits 77
(ctest's SKIP_RETURN_CODE) with a message, or fails when CI=true, since CI must run every real-data
test. Otherwise runs CMD and returns its exit code."""
import os
import subprocess
import sys


def main() -> int:
    args = sys.argv[1:]
    if "--" not in args:
        print("usage: require_data.py --require PATH ... -- CMD ...", file=sys.stderr)
        return 2
    split = args.index("--")
    opts, cmd = args[:split], args[split + 1:]
    required = [opts[i + 1] for i, a in enumerate(opts) if a == "--require"]
    missing = [p for p in required if not os.path.exists(p)]
    if missing:
        if os.environ.get("CI") == "true":
            print(f"missing real data (CI=true): {', '.join(missing)}", file=sys.stderr)
            return 1
        print(f"real data not found, skipping: {', '.join(missing)}")
        return 77
    return subprocess.call(cmd)


if __name__ == "__main__":
    sys.exit(main())
