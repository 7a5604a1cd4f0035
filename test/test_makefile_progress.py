"""`make venv` says what it is doing before each pip step (pip -q is silent for minutes while it
downloads the first time). Read from `make -n`, which prints the recipe without running it."""
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def venv_recipe(makefile: Path) -> list[str]:
    # -B: as if every prerequisite changed, so the whole recipe shows even with .venv set up
    done = subprocess.run(["make", "-n", "-B", "-f", str(makefile), "venv"], cwd=REPO,
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def test_each_pip_step_is_announced_first():
    lines = venv_recipe(REPO / "Makefile")
    pip_steps = [i for i, line in enumerate(lines) if " -m pip " in line and " install " in line]
    assert len(pip_steps) >= 2
    for i in pip_steps:
        assert lines[i - 1].startswith("echo ") and "installing" in lines[i - 1], lines[i - 1]
