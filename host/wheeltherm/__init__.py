"""wheeltherm host tools: the double reference model through ctypes, session
files, CAN log conversion, replay, reports and diagnosis."""

__version__ = "0.1.0"
