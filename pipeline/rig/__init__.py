"""The host side of the rig: serial protocol, link, capture, raw files, ingest, calibration and trials.

It opens ports and speaks the protocol; it never starts a virtual rig (that is
``pipeline/vrig``, chosen by the stages).
"""
