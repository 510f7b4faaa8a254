"""Datasets on disk: the store (format, writer, loader) and the content-addressed cache.

See :mod:`dynobs.data.store` for the format and conventions and
:mod:`dynobs.data.cache` for atomic writes and cache keys.
"""

from .cache import (atomic_path, cached_dataset, config_hash, save_npz_atomic, write_json_atomic,
                    write_text_atomic)
from .store import Dataset, DatasetWriter, SnapshotGrid, load_dataset

__all__ = [
    "Dataset", "DatasetWriter", "SnapshotGrid", "load_dataset", "cached_dataset", "config_hash",
    "atomic_path", "write_json_atomic", "write_text_atomic", "save_npz_atomic",
]
