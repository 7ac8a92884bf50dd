"""The README's cost estimate of a campaign: a run's work scales with its spheres and with one
over its time step."""
import pytest

from dem.faces.readme import run_work
from dem.study import campaign


def test_a_run_with_a_tenth_of_the_time_step_or_twice_the_particles_is_that_much_more_work():
    base = campaign.spec(22, 2.2, 39, fidelity="quick", count=150)
    finer = campaign.spec(22, 2.2, 39, fidelity="quick", count=150, dt_fraction=0.1)
    more = campaign.spec(22, 2.2, 39, fidelity="quick", count=300)
    ratio_dt = base.scene().dt / finer.scene().dt
    assert run_work(finer) / run_work(base) == pytest.approx(ratio_dt, rel=1e-12)
    assert run_work(more) / run_work(base) == pytest.approx(2.0, rel=0.1)   # the same size mix
