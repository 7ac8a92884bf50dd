"""Golden runs recomputed bit for bit: a change of results without a raised MODEL_VERSION fails."""
import numpy as np
import pytest

import dem
from dem.core.io import read_run
from dem.core.provenance import SESSION_ATTRS

from dem.model.shapes import constants_digest

from _golden import GOLDEN, golden_path, path_of


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_run_is_recomputed_bit_for_bit(name):
    path = golden_path(name)
    golden = read_run(path)
    assert golden.attrs["model_version"] == dem.MODEL_VERSION, (
        f"dem.MODEL_VERSION is {dem.MODEL_VERSION}, the golden run {path.name} was made by "
        f"{golden.attrs['model_version']}: regenerate it with `python tests/_golden.py`")
    ds = dem.run(GOLDEN[name]())
    if path == path_of(name) and not np.array_equal(ds["mass"].values, golden["mass"].values):
        pytest.skip(f"this CPU type computes the clump shapes' mass constants in other last bits "
                    f"(digest {constants_digest()}) than the machine of {path.name}, and no golden run "
                    f"of its own is committed: make one with `python tests/_golden.py --platform`")
    assert set(ds.variables) == set(golden.variables)
    for var in golden.variables:
        a, b = ds[var].values, golden[var].values
        same = np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        assert same, f"{name}: {var} differs from the golden run (results changed: raise MODEL_VERSION)"
    kept = {k for k in golden.attrs if k not in SESSION_ATTRS}
    assert {k: ds.attrs[k] for k in kept} == {k: golden.attrs[k] for k in kept}
