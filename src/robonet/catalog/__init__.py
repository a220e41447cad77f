"""The metadata table: build, update, filter, persist."""

from robonet.catalog.catalog import BuildStats, Catalog
from robonet.catalog.metadata import file_row

__all__ = ["BuildStats", "Catalog", "file_row"]
