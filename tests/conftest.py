def pytest_terminal_summary(terminalreporter):
    """Print the fuzzing tally (issue 8: tried, named errors, ran, crashed)."""
    import sys
    mod = sys.modules.get("test_fuzz") or sys.modules.get("tests.test_fuzz")
    tally = getattr(mod, "TALLY", None)
    if tally and any(tally.values()):
        terminalreporter.write_line(
            "fuzzed configurations: " + ", ".join(f"{k} {v}" for k, v in tally.items()))
