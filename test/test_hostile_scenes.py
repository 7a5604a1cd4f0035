"""impetus-sim on hostile scene files: every one ends, within seconds and a 2 GiB address space,
with exit code 2 and one short stderr line naming the key (no traceback, no hang, no kill)."""
from __future__ import annotations

import re
import resource
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from hostile_corpus import CASES, GOOD

MEMORY_LIMIT = 2 << 30  # bytes of address space: a scene that asks for more must be refused first
BAD_TIMEOUT = 20.0  # s: a refusal takes well under a second; a hang or a huge read takes longer
GOOD_TIMEOUT = 300.0  # s: a cold kernel cache compiles the controls' kernel variant once
WORKERS = 2  # concurrent subprocesses: CI machines have 2 cores
MAX_LINE = 300


@dataclass
class Result:
    rc: int | None  # None: killed at the timeout
    stdout: str
    stderr: str
    wall: float


def _command() -> list[str]:
    script = Path(sys.executable).with_name("impetus-sim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "impetus_ros.physics.cli"]


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def _scene_argument(case_dir: Path, content) -> str:
    if callable(content):
        return content(case_dir)
    (case_dir / "s.yaml").write_bytes(content if isinstance(content, bytes) else content.encode())
    return "s.yaml"  # relative, run from case_dir: the message quotes a short name


def _run_all(jobs) -> dict[str, Result]:
    """Run (name, directory, scene argument, timeout) jobs, WORKERS at a time. Popen is called from
    this thread only (preexec_fn is unsafe from worker threads); output goes to files, not pipes."""
    pending, running, results = list(jobs), {}, {}
    while pending or running:
        while pending and len(running) < WORKERS:
            name, cwd, arg, timeout = pending.pop(0)
            out, err = open(cwd / "stdout.txt", "w+b"), open(cwd / "stderr.txt", "w+b")
            proc = subprocess.Popen(_command() + ["--scene", arg, "--steps", "1"], cwd=cwd,
                                    stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                    preexec_fn=_limit_memory)
            running[name] = (proc, time.monotonic(), timeout, out, err)
        time.sleep(0.01)
        for name, (proc, t0, timeout, out, err) in list(running.items()):
            wall = time.monotonic() - t0
            if proc.poll() is None and wall < timeout:
                continue
            if proc.returncode is None:
                proc.kill()
            proc.wait()
            rc = proc.returncode if wall < timeout else None
            texts = []
            for f in (out, err):
                f.seek(0)
                texts.append(f.read().decode("utf-8", "replace"))
                f.close()
            results[name] = Result(rc, texts[0], texts[1], wall)
            del running[name]
    return results


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    jobs = []
    for i, (name, content, *_rest) in enumerate(CASES + GOOD):
        d = tmp_path_factory.mktemp(f"c{i}", numbered=False)
        timeout = BAD_TIMEOUT if i < len(CASES) else GOOD_TIMEOUT
        jobs.append((name, d, _scene_argument(d, content), timeout))
    return _run_all(jobs)


def test_corpus_is_large_and_names_unique():
    names = [c[0] for c in CASES + GOOD]
    assert len(CASES) >= 100 and len(names) == len(set(names))


@pytest.mark.parametrize("name,expected,rc", [(c[0], c[2], c[3]) for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_scene_ends_in_one_line(results, name, expected, rc):
    r = results[name]
    assert r.rc is not None, f"still running after {BAD_TIMEOUT:g} s; stderr: {r.stderr[-500:]!r}"
    lines = r.stderr.splitlines()
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.rc == rc, f"exit code {r.rc}; stderr: {r.stderr[-500:]!r}"
    assert len(lines) == 1, f"{len(lines)} stderr lines: {r.stderr[:1000]!r}"
    line = lines[0]
    assert line.startswith("impetus-sim: ") and len(line) < MAX_LINE, line[:1000]
    assert re.search(expected, line), line


@pytest.mark.parametrize("name", [g[0] for g in GOOD])
def test_good_scene_runs(results, name):
    r = results[name]
    assert r.rc == 0, f"exit code {r.rc}; stderr: {r.stderr[-2000:]!r}"
    assert "; 1 in all)" in r.stdout and "Traceback" not in r.stderr


@pytest.mark.parametrize("fault", ["NonFiniteStateError", "RunawayStateError"])
def test_a_simulation_fault_exits_3_in_one_line(monkeypatch, capsys, fault):
    from impetus_ros.physics import cli, world

    def step(self, n=1):
        raise getattr(world, fault)("state went bad at step 0 (particle 0)\nsecond line")

    monkeypatch.setattr(world.World, "step", step)
    assert cli.main(["--scene", "config/bounce.yaml", "--steps", "1"]) == 3
    assert capsys.readouterr().err.splitlines() == ["impetus-sim: state went bad at step 0 (particle 0) second line"]


def test_a_refusal_by_world_names_the_file(capsys, tmp_path):
    from impetus_ros.physics import cli

    f = tmp_path / "x.yaml"
    f.write_text("world: {device: cpu, dt: 0.1, substeps: 1}\nparticles: [{position: [0, 0, 1], radius: 0.05}]\n")
    assert cli.main(["--scene", str(f), "--steps", "1"]) == 2
    assert re.fullmatch(rf"impetus-sim: {re.escape(str(f))}: world\.dt: dt/substeps .*\n", capsys.readouterr().err)
