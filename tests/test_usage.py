"""The one command-line convention (femcheck.usage): absent options are None, given but
empty ones a UsageError naming the option, raised by the subcommands themselves."""

import argparse

import pytest

from femcheck.usage import UsageError, parse_levels, parse_list, split_list


def test_split_list_absent_is_none_and_items_are_stripped():
    assert split_list(None, "--cases") is None
    assert split_list(" a, b ,,c ", "--cases") == ["a", "b", "c"]


@pytest.mark.parametrize("text", ["", ",", " , ,"])
def test_split_list_given_but_empty_names_the_option(text):
    with pytest.raises(UsageError, match="--adapters .* names nothing"):
        split_list(text, "--adapters")


def test_parse_list_converts_and_names_the_bad_option():
    assert parse_list("1e-2,0.5", "--targets", float, "numbers") == [1e-2, 0.5]
    assert parse_list(None, "--targets", float, "numbers") is None
    with pytest.raises(UsageError, match="--targets expects comma-separated numbers, got 'a,1'"):
        parse_list("a,1", "--targets", float, "numbers")


def test_parse_levels_rules():
    assert parse_levels(None) is None
    assert parse_levels("0, 2") == [0, 2]
    with pytest.raises(UsageError, match="names no level"):
        parse_levels(",")
    with pytest.raises(UsageError, match="got -3 in '1,-3'"):
        parse_levels("1,-3")
    with pytest.raises(UsageError, match="--fit expects comma-separated integers"):
        parse_levels("1.5", "--fit")


def test_stress_raises_the_usage_error_itself(tmp_path):
    """The subcommand raises (the CLI reports it once), rather than printing and returning 2."""
    from femcheck import stress

    args = argparse.Namespace(studies="nosuch", size="tiny", report_dir=tmp_path / "r", quiet=True)
    with pytest.raises(UsageError, match="nosuch"):
        stress.run(args)
    assert not (tmp_path / "r").exists()
