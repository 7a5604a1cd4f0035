"""impetus-bag --help lists every subcommand, each with a line saying what it does."""
import re

import pytest

from impetus_ros.bag.cli import main

SUBCOMMANDS = ("info", "plot", "reindex", "render")


def test_help_lists_every_subcommand_with_what_it_does(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    listing = text[text.index("subcommands:"):]
    for name in SUBCOMMANDS:
        assert re.search(rf"^    {name}\s+\w", listing, re.MULTILINE), (name, listing)


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_each_subcommand_has_its_own_help(name, capsys):
    with pytest.raises(SystemExit) as done:
        main([name, "--help"])
    assert done.value.code == 0
    assert f"usage: impetus-bag {name}" in capsys.readouterr().out
