"""Hardware adapters: a UR e-series arm (ur-rtde), a RealSense camera, an LLRP RFID reader.

Each adapter implements a protocol of :mod:`rfgrasp_bt.interfaces` over a thin transport (the vendor
library's objects, or a socket) that it is handed; the ``connect_*`` functions import the vendor
library (``pip install 'rfgrasp-bt[hw]'``) only when called, so the core runs without the extra.
"""
