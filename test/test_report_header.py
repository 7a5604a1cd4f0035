"""A report's first line names the commit measured: IMPETUS_COMMIT where a tree travelled without
its .git (the GPU machine), even inside another checkout whose HEAD git would give."""
from impetus_ros.bench.validation.sweep import header


def test_the_header_names_the_commit_the_environment_gives(monkeypatch):
    monkeypatch.setenv("IMPETUS_COMMIT", "abc1234")
    line = header("Card X", "python -m something")
    assert line.startswith("Device **Card X**, commit abc1234, ") and line.endswith("`python -m something`")


def test_without_it_the_header_names_gits_head(monkeypatch):
    import subprocess
    from pathlib import Path
    monkeypatch.delenv("IMPETUS_COMMIT", raising=False)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                          cwd=Path(__file__).parent).stdout.strip() or "?"
    assert f", commit {head}, " in header("cpu", "x")
