"""Run files are lossless and compact: what ``write_run`` stores reads back identical (strings
keep their numpy unicode dtype), string variables are compressed, and every run that
``data/runs/standard/`` ships stays under the 1 MB per file that the repository allows."""
import numpy as np
import xarray as xr

from dem.core.io import read_run, write_run
from dem.paths import DATA

SHAPES = np.array(["sphere", "dimer", "trimer", "triangle", "tetrahedron", "quad"])


def _dataset(n):
    rng = np.random.default_rng(7)
    return xr.Dataset(
        {"shape": ("particle", SHAPES[rng.integers(0, len(SHAPES), n)]),
         "mass": ("particle", rng.random(n), {"units": "kg"})},
        coords={"particle": np.arange(n), "xyz": ["x", "y", "z"]},
        attrs={"seed": 7})


def test_a_written_run_reads_back_identical_with_its_string_dtypes(tmp_path):
    ds = _dataset(500)
    back = read_run(write_run(ds, tmp_path / "run.nc"))
    xr.testing.assert_identical(back, ds)
    assert back["shape"].dtype.kind == "U" and back["xyz"].dtype.kind == "U"


def test_string_variables_are_compressed(tmp_path):
    """10 000 shape names of up to 11 characters: compressed they take a small part of the
    110 kB that their characters alone would take uncompressed."""
    ds = _dataset(10_000)[["shape"]]
    size = write_run(ds, tmp_path / "run.nc").stat().st_size
    plain = write_run(ds, tmp_path / "plain.nc", compress=False).stat().st_size
    assert size < 40_000 < plain


def test_every_shipped_standard_run_is_under_one_megabyte():
    files = sorted((DATA / "runs" / "standard").glob("*.nc"))
    assert files
    assert [(f.name, f.stat().st_size) for f in files if f.stat().st_size >= 1_000_000] == []
