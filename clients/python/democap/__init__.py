"""democap: a Python client of democap-server (docs/python.md).

    import democap
    c = democap.connect("127.0.0.1:50551")
    obs = c.frames("12")            # dict of NumPy arrays, the HDF5 obs/ fields
    c.export_hdf5(["12", "13"], "demos.hdf5")
"""
from democap.arrays import OBS_KEYS, frames_to_arrays
from democap.client import Client, ExportError, connect

__all__ = ["Client", "ExportError", "OBS_KEYS", "connect", "frames_to_arrays"]
