"""Where the hub keeps trajectory files: a local folder or any fsspec filesystem.

Files are content-addressed (``<area>/<sha[:2]>/<sha>.hdf5``), so a contributor's file
name never becomes a path, and they appear atomically: written under a temporary name
that no listing picks up (no ``.hdf5`` suffix), then renamed.
"""

from __future__ import annotations

import os
import re
import uuid
from typing import IO

import fsspec

COLLECTION, QUARANTINE = "collection", "quarantine"
_SUFFIX = ".hdf5"
_SHA256 = re.compile("[0-9a-f]{64}")


class Storage:
    def __init__(self, url: str):
        self.url = url.rstrip("/")
        self.fs, self.base = fsspec.core.url_to_fs(self.url)
        self.base = self.base.rstrip("/")
        for area in (COLLECTION, QUARANTINE):
            self.fs.makedirs(f"{self.base}/{area}", exist_ok=True)

    @staticmethod
    def key(area: str, sha256: str) -> str:
        """The key of a file by the hash the server computed: 64 hex digits, nothing else, so
        no value that came from inside a file can become a path."""
        if not isinstance(sha256, str) or not _SHA256.fullmatch(sha256):
            raise ValueError(f"not a sha256 hex digest: {str(sha256)[:80]!r}")
        return f"{area}/{sha256[:2]}/{sha256}{_SUFFIX}"

    def area_url(self, area: str) -> str:
        """The folder (path or URL) of one area, as :class:`Catalog` takes it."""
        return f"{self.url}/{area}"

    def _path(self, key: str) -> str:
        return f"{self.base}/{key}"

    def put(self, key: str, local_path: str) -> None:
        """Copy a local file to ``key``; readers see the whole file or none of it."""
        target = self._path(key)
        self.fs.makedirs(os.path.dirname(target), exist_ok=True)
        tmp = f"{target}.part-{uuid.uuid4().hex}"
        self.fs.put_file(local_path, tmp)
        try:
            self.fs.mv(tmp, target)
        finally:
            if self.fs.exists(tmp):
                self.fs.rm(tmp)

    def move(self, key: str, to: str) -> None:
        """Rename a stored file (an atomic rename on a local folder)."""
        self.fs.makedirs(os.path.dirname(self._path(to)), exist_ok=True)
        self.fs.mv(self._path(key), self._path(to))

    def open(self, key: str) -> IO[bytes]:
        return self.fs.open(self._path(key), "rb")

    def read(self, key: str) -> bytes:
        return self.fs.cat_file(self._path(key))

    def delete(self, key: str) -> None:
        if self.fs.exists(self._path(key)):
            self.fs.rm(self._path(key))

    def keys(self, area: str) -> list[str]:
        """Every stored file of ``area``, as keys (temporary files excluded)."""
        prefix = f"{self.base}/"
        return sorted(name[len(prefix):] for name in self.fs.find(f"{self.base}/{area}")
                      if name.endswith(_SUFFIX) and "/.robonet/" not in name)

    def leftovers(self) -> list[str]:
        """Temporary files of interrupted writes (none is ever visible as a trajectory)."""
        return [name for name in self.fs.find(self.base) if ".part-" in os.path.basename(name)]

    def remove_leftovers(self) -> None:
        for name in self.leftovers():
            self.fs.rm(name)
