"""image2bim: photos or video of an existing building to walls, doors and windows (bim.json, metres, z up).

The engine is a chain of stages (see ``pipeline.py``); each reads its inputs from a job's
workspace folder and writes its outputs there (``workspace.py`` spells every path).
"""

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"


def _ensure_libusb() -> None:
    """Make open3d importable on Linux machines without the system libusb.

    open3d's Linux wheels link libusb-1.0.so.0, which a fresh machine may lack (Debian package
    libusb-1.0-0). The ``libusb-package`` wheel (a core dependency on Linux) ships the same library;
    loading it globally first lets the dynamic linker resolve open3d's dependency by its soname, so
    a plain ``pip install`` is enough. One dlopen, no search, nothing when the system has it.
    """
    import sys

    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL("libusb-1.0.so.0", mode=ctypes.RTLD_GLOBAL)
    except OSError:
        try:
            import libusb_package

            ctypes.CDLL(str(libusb_package.get_library_path()), mode=ctypes.RTLD_GLOBAL)
        except (ImportError, OSError, TypeError):
            pass  # open3d's own ImportError will then name the missing library


_ensure_libusb()
