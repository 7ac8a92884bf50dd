"""The threaded step gives the serial step's results bit for bit, for any thread count: a short
screen run (clumps, friction, rolling, mesh, feed, periodic width, the moving back wall) with
1, 2 and 4 threads in a process that allows 4, the threaded step used from the first sphere
on; and it runs on the threading layer that environment.txt names."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import xarray as xr

from dem.core.kernels.jit import THREADING_LAYER

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = textwrap.dedent("""
    import sys
    import numba
    import dem.core.engine
    from dem import run
    from dem.banana.presets import banana_screen
    from dem.core.io import write_run
    dem.core.engine.THREADED_MIN_SPHERES = 1          # the threaded step however few spheres are in
    scene = banana_screen(22.0, 2.2, 39.0, fidelity="quick", seed=3, count=30, time_limit=0.25)
    for threads in (1, 2, 4):
        write_run(run(scene, threads=threads), f"{sys.argv[1]}/screen_{threads}.nc")
    print(numba.threading_layer())
""")


def test_one_two_and_four_threads_give_the_same_datasets_bit_for_bit(tmp_path):
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], cwd=ROOT, capture_output=True,
                          text=True, timeout=1800,
                          # 4 threads on fewer cores: an idle thread sleeps at once instead of
                          # spinning on a core the thread it waits for needs (the bits are the same)
                          env={**os.environ, "NUMBA_NUM_THREADS": "4", "GOMP_SPINCOUNT": "0"})
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split()[-1] == THREADING_LAYER
    serial = xr.load_dataset(tmp_path / "screen_1.nc")
    assert serial.attrs["steps"] > 10_000
    for threads in (2, 4):
        ds = xr.load_dataset(tmp_path / f"screen_{threads}.nc")
        assert set(ds.variables) == set(serial.variables)
        for var in serial.variables:
            a, b = serial[var].values, ds[var].values
            assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{threads} threads: {var}"


def test_environment_txt_names_the_threading_layer():
    text = (ROOT / "environment.txt").read_text()
    assert f"threading layer: {THREADING_LAYER}" in text


def test_a_thread_count_out_of_range_is_refused_by_name():
    import numba
    import pytest
    from dem.core.engine import thread_count
    assert thread_count(None) == numba.config.NUMBA_NUM_THREADS
    for bad in (0, numba.config.NUMBA_NUM_THREADS + 1, 1.5, True):
        with pytest.raises(ValueError, match=r"threads = .*allowed: a whole number from 1 to"):
            thread_count(bad)
