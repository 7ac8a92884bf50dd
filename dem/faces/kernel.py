"""The project's Jupyter kernel ("banana-dem"): ipykernel, less one warning that is not news.

A plain ``papermill`` run gives a kernel no CurveZMQ keys, and ipykernel then warns "Kernel is
running over TCP without encryption" on the terminal. With every socket on the loopback
(papermill's and Lab's default) nothing leaves the machine, so that warning is dropped; on
any other address it stays. ``python -m dem.faces.kernel -f <connection file>`` starts the
kernel (what the kernelspec runs); ``python -m dem.faces.kernel install`` writes the
kernelspec into the running Python's prefix (``make setup``).
"""
from __future__ import annotations

import ipaddress
import logging
import sys
import tempfile
from pathlib import Path

NAME, DISPLAY_NAME = "banana-dem", "banana-screen DEM"
PLAIN_TCP = "Kernel is running over TCP without encryption"


class LoopbackTcp(logging.Filter):
    """Drops ipykernel's plain-TCP warning where the kernel listens on the loopback only."""

    def __init__(self, app):
        super().__init__()
        self.app = app

    def filter(self, record) -> bool:
        if not str(record.msg).startswith(PLAIN_TCP):
            return True
        try:
            return not ipaddress.ip_address(self.app.ip).is_loopback
        except ValueError:                 # a host name
            return self.app.ip != "localhost"


def install() -> str:
    """Write the kernelspec into ``sys.prefix`` (its argv starts this module); returns its folder."""
    from ipykernel.kernelspec import write_kernel_spec
    from jupyter_client.kernelspec import KernelSpecManager
    argv = [sys.executable, "-Xfrozen_modules=off", "-m", "dem.faces.kernel", "-f", "{connection_file}"]
    with tempfile.TemporaryDirectory() as tmp:
        source = write_kernel_spec(Path(tmp) / NAME, overrides={"argv": argv, "display_name": DISPLAY_NAME})
        return KernelSpecManager().install_kernel_spec(source, NAME, prefix=sys.prefix)


def main():
    """Start the kernel, as ``ipykernel_launcher`` does, with the ``LoopbackTcp`` filter."""
    from ipykernel import kernelapp
    app = kernelapp.IPKernelApp.instance()
    app.log.addFilter(LoopbackTcp(app))
    app.initialize()
    app.start()


if __name__ == "__main__":
    if len(sys.argv) == 2 and sys.argv[1] == "install":
        print(install())
    else:
        if sys.path[0] == "" or Path(sys.path[0]) == Path.cwd():   # as ipykernel_launcher: IPython
            del sys.path[0]                                          # adds the cwd back itself
        main()
