"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

__version__: str
