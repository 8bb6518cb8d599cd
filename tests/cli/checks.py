"""The CLI tests' one way of reporting: named checks, each with the problems it found."""


def report(checks: dict) -> int:
    """Prints ok/FAIL per check with its problems; returns the process exit code (1 if any failed)."""
    failed = 0
    for name, problems in checks.items():
        print(("ok   " if not problems else "FAIL ") + name)
        for problem in problems:
            print("     ", problem)
        failed += bool(problems)
    print(f"{len(checks) - failed} passed, {failed} failed")
    return 1 if failed else 0
