"""Seeds are a set: a repeated seed is refused by name, and an empty item of a typed list is an
error, at every entry that takes seeds (make reproduce's and make crosscode's --seeds, the
campaign's Python functions); the notebooks' parameter is in test_validation."""
import pytest

from dem.faces import crosscode as crosscode_cli
from dem.faces import reproduce
from dem.study import campaign, reproduction, seedset, surface


@pytest.mark.parametrize("argv,message", [
    (["--seeds", "0", "0", "1"], "--seeds = [0, 0, 1]: seed 0 is repeated"),
    (["--seeds", "0,1,,2"], "--seeds = '0,1,,2': item 3 is empty"),
    (["--seeds", "0,1", "1"], "--seeds = [0, 1, 1]: seed 1 is repeated"),
])
def test_make_reproduce_refuses_repeated_or_empty_seeds_before_any_work(argv, message, capsys):
    with pytest.raises(SystemExit) as stop:
        reproduce.main(argv)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_make_crosscode_refuses_a_repeated_seed(capsys):
    with pytest.raises(SystemExit):
        crosscode_cli.main(["--code", "engine", "--engine-seeds", "3", "3"])
    assert "--engine-seeds = [3, 3]: seed 3 is repeated" in capsys.readouterr().err


@pytest.mark.parametrize("build", [
    lambda s: campaign.paper_campaign("quick", s), lambda s: campaign.single_factor("angle", "quick", s),
    lambda s: campaign.orthogonal("quick", s), lambda s: campaign.replicated_seeds(s),
    lambda s: reproduction.runs("quick", s), lambda s: surface.runs("quick", s)])
def test_the_campaigns_python_functions_refuse_a_repeated_seed(build):
    with pytest.raises(ValueError, match=r"seeds = \[1, 0, 1\]: seed 1 is repeated"):
        build([1, 0, 1])
    assert len(build([1, 0])) > 0


def test_typed_seeds_read_in_their_order():
    assert seedset.parse("[2, 0, 1]") == [2, 0, 1] == seedset.parse("2 0 1") == seedset.parse(" 2,0 , 1 ")
    assert seedset.option(["2", "0"], "--seeds") == [2, 0] == seedset.option(["2,0"], "--seeds")
