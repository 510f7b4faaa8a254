"""Datasets on disk: the store (format, writer, loader), content ids and the content-addressed cache.

See :mod:`dynobs.data.store` for the format and conventions, :mod:`dynobs.data.integrity`
for content ids and the checks made on every load, and :mod:`dynobs.data.cache` for
atomic writes, cache keys and cache entries. ``python -m dynobs.data verify <path>``
checks entries in full (datasets, POD bases, impulse responses, sealed arrays).
"""

from .cache import (CacheUnusable, atomic_path, cached_arrays, cached_dataset, cached_entries, cached_entry, config_hash,
                    discard, publish, save_npz_atomic, write_json_atomic, write_text_atomic)
from .integrity import DamagedEntry, Record, check_entry, seal
from .store import Dataset, DatasetWriter, SnapshotGrid, load_dataset

__all__ = [
    "Dataset", "DatasetWriter", "SnapshotGrid", "load_dataset", "cached_arrays", "cached_dataset", "cached_entries",
    "cached_entry", "config_hash",
    "atomic_path", "write_json_atomic", "write_text_atomic", "save_npz_atomic", "publish", "discard",
    "CacheUnusable", "DamagedEntry", "Record", "check_entry", "seal",
]
