"""docs/benchmarks.md and the README's benchmark headline are what bench/docs_page.py makes from
bench/results/*.md: regenerated here, they must equal the committed files, and the headline's
figures must be those of the results file each line names."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

from impetus_ros.bench import docs_page

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "impetus_ros" / "bench" / "results"


def test_the_committed_page_is_the_generated_one():
    committed = (REPO / "docs" / "benchmarks.md").read_text()
    assert committed == docs_page.page(RESULTS), \
        "docs/benchmarks.md is out of date: run python -m impetus_ros.bench.docs_page"


def test_the_readme_headline_is_the_generated_one():
    readme = (REPO / "README.md").read_text()
    assert readme.count(docs_page.HEADLINE_START) == 1 and readme.count(docs_page.HEADLINE_END) == 1
    assert readme == docs_page.with_headline(readme, docs_page.headline(RESULTS)), \
        "the README's benchmark headline is out of date: run python -m impetus_ros.bench.docs_page"
    assert docs_page.main(["--check"]) == 0


def test_every_results_file_is_on_the_page_whole():
    text = docs_page.page(RESULTS)
    files = sorted(RESULTS.glob("*.md"))
    assert files
    for f in files:
        assert f"`impetus_ros/bench/results/{f.name}`" in text or f"### {f.stem}" in text, f.name
        for line in f.read_text().splitlines():
            if line.startswith("|"):
                assert line in text, f"{f.name}: row missing from the page: {line[:80]}"


def test_the_headline_quotes_the_results_file_each_line_names():
    lines = [line for line in docs_page.headline(RESULTS) if "(`throughput_" in line]
    assert 1 <= len(lines) <= 3
    for line in lines:
        name = re.search(r"\(`(throughput_\w+\.md)`\)", line).group(1)
        text = (RESULTS / name).read_text()
        card = re.search(r"\*\*(.+?)\*\*", text).group(1)
        assert f"**{card}**" in line  # the card (or CPU) that measured it, as the file names it
        commit = re.search(r"commit (\w+)", text).group(1)
        assert f"(commit {commit})" in line
        rate, n, ratio = re.search(r": ([\d.]+e\d+) particle-steps/s at ([\d,]+) particles, ([\d.]+)×", line).groups()
        rows = [r.split("|") for r in text.splitlines() if r.startswith("|") and "| dem sorted |" in r]
        sizes = [int(r[1].strip()) for r in rows]
        assert int(n.replace(",", "")) == max(sizes)  # the largest N the file has
        row = rows[sizes.index(max(sizes))]
        assert float(rate) == float(f"{float(row[4]):.2e}")
        assert float(ratio) == round(float(row[5]), 2)


def bed_rate_file(tmp_path, text: str):
    """A results folder holding one card's bed_rate_Card_X.md of ``text``."""
    results = tmp_path / "results"
    results.mkdir()
    (results / "bed_rate_Card_X.md").write_text(text)
    return results


def test_the_peer_line_quotes_the_bed_and_force_files_it_names(tmp_path):
    results = bed_rate_file(
        tmp_path, "# One bed\n\nCodes: DEME 3.0.19, impetus_ros abc1234 (warp 1.19.0).\n\n"
        "| N | case | ours / DEME |\n|---:|---|---:|\n| 1000 | resting | 9.00 |\n| 5000 | resting | 3.00 |\n\n"
        "rested longer:\n\n| N | case | ours / DEME |\n|---:|---|---:|\n| 5000 | resting | 2.50 |\n"
        "| 5000 | stirred | 1.25 |\n")
    lines = docs_page.peer_lines(results)
    assert lines == ["- **Card X**, against Chrono DEM-Engine on the same card (commit abc1234): 2.50× its "
                     "sphere-steps/s on a resting bed of 5,000 grains, 1.25× stirred (`bed_rate_Card_X.md`)."]
    (results / "terramechanics_vs_deme_Card_X.md").write_text(
        "| measure | over | difference | bias | scatter (ours vs ours) | goal ≤ 10% |\n|---|---|---:|---:|---:|---|\n"
        "| plate pressure, plate_narrow (b 4 cm) | z | 14% | 1% | 15% | x |\n"
        "| wheel drawbar pull | s | 34% | 34% | — | y |\n")
    assert docs_page.peer_lines(results)[0].endswith(
        "1.25× stirred (`bed_rate_Card_X.md`); mean difference of the force curves (ours against itself on another "
        "device): plate_narrow 14% (15%), wheel drawbar pull 34% (—) (`terramechanics_vs_deme_Card_X.md`).")
    assert docs_page.peer_lines(RESULTS)  # the committed results have one


def test_the_peer_line_gives_the_smaller_beds_of_the_same_table(tmp_path):
    results = bed_rate_file(
        tmp_path, "Codes: DEME 3.0.19, impetus_ros abc1234 (warp 1.19.0).\n\n"
        "| N | case | ours / DEME |\n|---:|---|---:|\n"
        "| 100 | resting | 20.00 |\n| 100 | stirred | 12.00 |\n| 5000 | resting | 2.50 |\n| 5000 | stirred | 1.25 |\n"
        "| 1000 | resting | 9.00 |\n| 1000 | stirred | 8.50 |\n")
    assert docs_page.peer_lines(results) == [
        "- **Card X**, against Chrono DEM-Engine on the same card (commit abc1234): 2.50× its sphere-steps/s on "
        "a resting bed of 5,000 grains, 1.25× stirred, at 1,000: 9.00× resting, 8.50× stirred; 100: 20.00× "
        "resting, 12.00× stirred "
        "(`bed_rate_Card_X.md`)."]


def test_the_page_follows_a_changed_results_file(tmp_path):
    results = tmp_path / "results"
    shutil.copytree(RESULTS, results)
    f = results / "throughput_cpu.md"
    changed = f.read_text().replace("| 15625 | dem sorted |", "| 31250 | dem sorted |")
    assert changed != f.read_text()
    f.write_text(changed)
    (results / "newbench_cpu.md").write_text("A bench the page does not know yet.\n\n| a | b |\n|---|---|\n| 1 | 2 |\n")
    text = docs_page.page(results)
    assert text != docs_page.page(RESULTS)
    assert "| 31250 | dem sorted |" in text and "| 1 | 2 |" in text
    assert "31,250 particles" in "\n".join(docs_page.headline(results))
