"""The threaded step gives the serial step's results bit for bit, for any thread count: a short
screen run (clumps, friction, rolling, mesh, feed, periodic width, the moving back wall) and
the closed box of clumps on a vibrating floor, with 1, 2 and 4 threads in a process that allows 4."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import xarray as xr

SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, "tests")
    import numba
    from _golden import box_scene, screen_scene
    from dem import run
    from dem.scenes import banana_screen
    from dem.io import write_run
    scenes = {"screen": banana_screen(22.0, 2.2, 39.0, fidelity="quick", seed=3, count=30, time_limit=0.25),
              "box": box_scene()}
    for name, scene in scenes.items():
        for threads in (1, 2, 4):
            write_run(run(scene, threads=threads), f"{sys.argv[1]}/{name}_{threads}.nc")
    print(numba.threading_layer())
""")


def test_one_two_and_four_threads_give_the_same_datasets_bit_for_bit(tmp_path):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], cwd=root, capture_output=True,
                          text=True, timeout=1800, env={**os.environ, "NUMBA_NUM_THREADS": "4"})
    assert done.returncode == 0, done.stderr[-3000:]
    for name in ("screen", "box"):
        serial = xr.load_dataset(tmp_path / f"{name}_1.nc")
        assert serial.attrs["steps"] > 10_000
        for threads in (2, 4):
            ds = xr.load_dataset(tmp_path / f"{name}_{threads}.nc")
            assert set(ds.variables) == set(serial.variables)
            for var in serial.variables:
                a, b = serial[var].values, ds[var].values
                assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{name}, {threads} threads: {var}"
