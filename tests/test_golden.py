"""Golden runs recomputed bit for bit on their CPU type (the shape constants digest they store):
a change of results without a raised MODEL_VERSION fails."""
import numpy as np
import pytest

import dem
from dem.core.io import read_run
from dem.core.provenance import SESSION_ATTRS

from dem.model.shapes import constants_digest

from _golden import DIGEST, GOLDEN, golden_path


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_run_is_recomputed_bit_for_bit(name):
    """Where this machine's shape constants digest is the golden file's (its CPU type), every
    variable and result attribute is recomputed bit for bit; the only skip: a golden file of
    another CPU type (another digest), which says both digests."""
    path = golden_path(name)
    golden = read_run(path)
    assert golden.attrs["model_version"] == dem.MODEL_VERSION, (
        f"dem.MODEL_VERSION is {dem.MODEL_VERSION}, the golden run {path.name} was made by "
        f"{golden.attrs['model_version']}: regenerate it with `python tests/_golden.py`")
    assert DIGEST in golden.attrs, f"{path.name} stores no {DIGEST}: regenerate it with `python tests/_golden.py`"
    here = constants_digest()
    if golden.attrs[DIGEST] != here:
        pytest.skip(f"another CPU type: {path.name} was made where the shape constants digest is "
                    f"{golden.attrs[DIGEST]}, this machine's is {here}; make its own golden runs with "
                    f"`python tests/_golden.py --platform`")
    ds = dem.run(GOLDEN[name]())
    assert set(ds.variables) == set(golden.variables)
    for var in golden.variables:
        a, b = ds[var].values, golden[var].values
        same = np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        assert same, f"{name}: {var} differs from the golden run (results changed: raise MODEL_VERSION)"
    kept = {k for k in golden.attrs if k not in SESSION_ATTRS | {DIGEST}}
    assert {k: ds.attrs[k] for k in kept} == {k: golden.attrs[k] for k in kept}
