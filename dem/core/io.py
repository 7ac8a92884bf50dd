"""Reading and writing run datasets: netCDF written atomically (temporary file, then rename);
checkpoints of runs in progress (.npz, also atomic)."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

#: default wall time (s) between two checkpoints of a run
CHECKPOINT_SECONDS = 300.0


def atomic_write(path, write) -> Path:
    """Call ``write(tmp)`` on a hidden temporary file beside ``path`` (.<name>.*.tmp), then
    rename it to ``path``: a reader never sees a partial file; a failed write leaves none,
    and the temporaries a killed earlier write of ``path`` left are removed first (one writer
    per path at a time)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for stale in path.parent.glob(f".{path.name}.*.tmp"):
        stale.unlink(missing_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_run(ds: xr.Dataset, path, compress: bool = True) -> Path:
    """Write ``ds`` to netCDF at ``path`` atomically. With ``compress``, every variable is
    zlib-compressed, strings too: they are stored as fixed-width character arrays (netCDF's
    variable-length strings cannot be compressed; a full-width run's 10 000 shape names
    would take half its file) and read back as the same strings."""
    encoding = {}
    for name, var in ds.variables.items():
        if compress and var.dtype.kind in "fiub":
            encoding[name] = {"zlib": True, "complevel": 4}
        elif compress and var.dtype.kind in "UO":
            encoding[name] = {"zlib": True, "complevel": 4, "dtype": "S1"}
    return atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding))


def read_run(path) -> xr.Dataset:
    """Open a run dataset fully into memory (the file is closed on return). Strings come
    back as numpy unicode arrays however they were stored (``write_run``'s character
    arrays decode to Python objects)."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    for name in [name for name, var in ds.variables.items() if var.dtype.kind == "O"]:
        ds[name] = ds[name].astype(str)
    return ds


def write_checkpoint(path, arrays: dict) -> Path:
    """Write named numpy arrays as an uncompressed .npz at ``path``, atomically."""
    def write(tmp):
        with open(tmp, "wb") as f:        # a file object: np.savez would append .npz to a name
            np.savez(f, **arrays)
    return atomic_write(path, write)


def read_checkpoint(path) -> dict:
    """The arrays of a checkpoint written by ``write_checkpoint``, name → array."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def write_vtk(path, position, radius, values: dict | None = None) -> Path:
    """Write spheres as a legacy-VTK point cloud (ParaView: Glyph by ``radius``), atomically.

    position (n, 3) m; radius (n,) m; values: extra point scalars, name → (n,)."""
    position = np.asarray(position, float)
    n = position.shape[0]
    lines = ["# vtk DataFile Version 3.0", "dem snapshot", "ASCII", "DATASET POLYDATA",
             f"POINTS {n} double"]
    lines += [f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in position]
    lines += [f"VERTICES {n} {2 * n}"] + [f"1 {i}" for i in range(n)]
    lines += [f"POINT_DATA {n}"]
    for name, arr in {"radius": radius, **(values or {})}.items():
        lines += [f"SCALARS {name} double 1", "LOOKUP_TABLE default"]
        lines += [f"{v:.9g}" for v in np.asarray(arr, float)]
    return atomic_write(path, lambda tmp: Path(tmp).write_text("\n".join(lines) + "\n"))
