"""The README and docs/*.md say what runs: every ```python and shell block runs as written (in a
temporary directory that sees the repository's config/, on the CPU), every ```yaml scene loads,
and the commands of blocks marked ``<!-- no-run -->`` (ROS, long runs, placeholders) still name
only options their tool's ``--help`` lists, parameters the node declares and targets the Makefile
has. Links between the pages resolve.

A block is illustrative only when the line before its fence is ``<!-- no-run -->`` or its
language is one this test does not run (```text)."""
from __future__ import annotations

import functools
import os
import re
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from impetus_ros.bag.cli import parser as bag_parser

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
BIN = Path(sys.executable).parent
NO_RUN = "<!-- no-run -->"
PYTHON, SHELL, YAML = {"python", "py"}, {"bash", "sh", "shell"}, {"yaml", "yml"}
KNOWN = PYTHON | SHELL | YAML | {"text", "xml", "console"}
SCRIPTS = {"impetus-sim", "impetus-bag", "impetus-record", "impetus-foxglove", "ball_driver", "sim_node"}
BAG_COMMANDS = set(next(a for a in bag_parser()._actions if a.choices).choices)  # impetus-bag's own
SECONDS = 60  # a block's budget on a busy CPU, Warp's kernel compiles included


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # of the opening fence, 1-based
    lang: str
    text: str
    run: bool

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"


def blocks_of(page: Path) -> list[Block]:
    lines = page.read_text().splitlines()
    found, i = [], 0
    while i < len(lines):
        m = re.match(r"^```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(1)
        j = i + 1
        while j < len(lines) and lines[j].rstrip() != "```":
            j += 1
        if j == len(lines):
            raise AssertionError(f"{page.name}:{start + 1}: fence never closed")
        before = next((lines[k].strip() for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        found.append(Block(page, start + 1, lang, "\n".join(lines[start + 1:j]) + "\n", before != NO_RUN))
        i = j + 1
    return found


BLOCKS = [b for p in PAGES for b in blocks_of(p)]


def of(langs, run=None):
    return [pytest.param(b, id=b.name) for b in BLOCKS
            if b.lang in langs and (run is None or b.run == run)]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A scratch directory with the repository's config/, the venv's scripts first on PATH."""
    (tmp_path / "config").symlink_to(REPO / "config")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PATH", f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    return tmp_path


def test_the_pages_have_blocks_and_every_fence_names_a_language():
    assert {p.name for p in PAGES} >= {"README.md", "ros_interface.md", "scene_format.md", "physics.md",
                                        "tools.md", "benchmarks.md"}
    unnamed = [b.name for b in BLOCKS if b.lang not in KNOWN]
    assert not unnamed, f"fences without a known language: {unnamed}"
    runnable = [b for b in BLOCKS if b.run and b.lang in PYTHON | SHELL]
    assert len(runnable) >= 8
    assert any(b.page.name == "README.md" and b.lang in PYTHON and b.run for b in BLOCKS)


@pytest.mark.parametrize("block", of(PYTHON, run=True))
def test_python_block_runs_as_written(block, workdir):
    t0 = time.perf_counter()
    exec(compile(block.text, block.name, "exec"), {"__name__": "__main__"})
    assert time.perf_counter() - t0 < SECONDS


@pytest.mark.parametrize("block", of(SHELL, run=True))
def test_shell_block_runs_as_written(block, workdir):
    r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", block.text], cwd=workdir,
                       capture_output=True, text=True, timeout=SECONDS)
    assert r.returncode == 0, f"{block.name}:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"


@pytest.mark.parametrize("block", of(YAML))
def test_yaml_block_parses_and_a_runnable_one_is_a_scene(block, tmp_path):
    yaml.safe_load(block.text)
    if block.run:
        from impetus_ros.physics import load_scene

        (tmp_path / "config").symlink_to(REPO / "config")
        scene = tmp_path / "scene.yaml"
        scene.write_text(block.text)
        load_scene(scene)


# ---- commands against the tools they name ---------------------------------------------------------

@functools.lru_cache(maxsize=None)
def help_of(*command: str) -> str:
    r = subprocess.run([*command, "--help"], capture_output=True, text=True, timeout=SECONDS,
                       env={**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"})
    assert r.returncode == 0, f"{' '.join(command)} --help: {r.stderr[-1000:]}"
    return r.stdout


@functools.lru_cache(maxsize=None)
def source_text(*globs: str) -> str:
    return "\n".join(p.read_text() for g in globs for p in sorted(REPO.glob(g)))


def commands(text: str):
    """Each simple command of a shell block as a token list (continuations joined, comments and
    placeholders like <this repo> harmless)."""
    for line in text.replace("\\\n", " ").splitlines():
        try:
            tokens = shlex.split(line, comments=True)
        except ValueError:
            continue
        cmd = []
        for t in tokens + [";"]:
            if t in {"&&", "||", ";", "|"}:
                if cmd:
                    yield cmd
                cmd = []
            else:
                cmd.append(t)


def options(args: list[str]) -> list[str]:
    """The option names among the arguments of a command or a usage line ([--fps 30] counts)."""
    out = []
    for a in args:
        a = a.strip("[]")
        if re.match(r"^--?[A-Za-z][\w-]*", a):
            out.append(a.split("=")[0])
    return out


def check_options(command: tuple[str, ...], args: list[str], where: str):
    text = help_of(*command)
    for opt in options(args):
        assert re.search(rf"(?<![\w-]){re.escape(opt)}(?![\w-])", text), \
            f"{where}: {' '.join(command)} has no option {opt}"


def check_ros_args(args: list[str], where: str):
    params = source_text("impetus_ros/ros/*.py")
    for i, a in enumerate(args):
        if a == "-p" and i + 1 < len(args):
            name = args[i + 1].split(":=")[0]
            assert f'"{name}"' in params, f"{where}: sim_node declares no parameter {name}"


def check_command(cmd: list[str], where: str):
    tool, rest = cmd[0], cmd[1:]
    if tool in {"ros2"} and rest[:2] == ["run", "impetus_ros"] and len(rest) >= 3:
        tool, rest = rest[2], rest[3:]
    elif tool == "ros2" and rest[:1] == ["launch"]:
        launch = (REPO / "launch" / rest[2]).read_text()
        for a in rest[3:]:
            name = a.split(":=")[0]
            assert f'"{name}"' in launch, f"{where}: {rest[2]} has no argument {name}"
        return
    elif tool == "ros2" and rest[:2] == ["param", "set"]:
        assert f'"{rest[3]}"' in source_text("impetus_ros/ros/*.py"), f"{where}: no parameter {rest[3]}"
        return
    elif tool == "ros2" and rest[:2] == ["service", "call"]:
        service = rest[2].rsplit("/", 1)[-1]
        assert f'"~/{service}"' in source_text("impetus_ros/ros/*.py"), f"{where}: no service {service}"
        return
    if tool == "make":
        targets = set(re.findall(r"^([\w-]+):", (REPO / "Makefile").read_text(), re.M))
        for t in rest:
            assert t in targets, f"{where}: the Makefile has no target {t}"
        return
    if tool in {"python", "python3"} and rest[:1] == ["-m"] and rest[1].startswith("impetus_ros"):
        check_options((sys.executable, "-m", rest[1]), rest[2:], where)
        return
    if tool not in SCRIPTS:
        return
    own, ros = (rest[:rest.index("--ros-args")], rest[rest.index("--ros-args") + 1:]) \
        if "--ros-args" in rest else (rest, [])
    check_ros_args(ros, where)
    if tool == "sim_node":  # its options are ROS arguments; it has no --help of its own
        assert not options(own), f"{where}: sim_node takes ROS arguments after --ros-args only"
        return
    command = (str(BIN / tool),)
    if tool == "impetus-bag":
        sub = next((a for a in own if a in BAG_COMMANDS), None)
        assert sub, f"{where}: impetus-bag needs one of {sorted(BAG_COMMANDS)}"
        command += (sub,)
    check_options(command, own, where)


@pytest.mark.parametrize("block", of(SHELL))
def test_commands_name_only_what_their_tools_have(block):
    for cmd in commands(block.text):
        check_command(cmd, block.name)


def test_the_command_check_catches_a_wrong_option_parameter_and_target():
    for bad in ("impetus-sim --scene x.yaml --stepz 10", "impetus-bag render BAG --fpz 30",
                "ros2 run impetus_ros sim_node --ros-args -p restitutoin:=0.5", "make demos",
                "python -m impetus_ros.bench.throughput --sizez 10"):
        with pytest.raises(AssertionError):
            for cmd in commands(bad):
                check_command(cmd, "probe")


# ---- the pages themselves ---------------------------------------------------------------------------

def anchors(page: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    out = set()
    for h in re.findall(r"^#+ (.*)$", page.read_text(), re.M):
        out.add(re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-"))
    return out


def test_links_between_pages_resolve():
    for page in PAGES:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"^[a-z]+://", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            assert dest.exists(), f"{page.name}: link to {target}: no such file"
            if anchor and dest.suffix == ".md":
                assert anchor in anchors(dest), f"{page.name}: link to {target}: no such heading"


def test_the_readme_is_what_a_newcomer_reads_in_ten_minutes():
    text = (REPO / "README.md").read_text()
    assert len(text.encode()) <= 15_000
    for must in ("make demo", "make test", "docs/demo.gif", "colcon build", "ros2 run impetus_ros sim_node",
                 "docs/ros_interface.md", "docs/scene_format.md", "docs/physics.md", "docs/tools.md",
                 "docs/benchmarks.md", "## Layout"):
        assert must in text, must
    assert "DEVELOPERS" not in text
    assert "|---:|" not in text, "benchmark tables belong in docs/benchmarks.md"
