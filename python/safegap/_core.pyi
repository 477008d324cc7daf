"""Type stubs of the compiled core, checked with ``python -m mypy.stubtest safegap._core``."""

__all__ = ["__version__"]

__version__: str
