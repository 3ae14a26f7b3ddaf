"""The netCDF store of a parameter sweep: one file per material and numerics, a journal,
a lock, provenance, checksums.

One store is one netCDF4 file holding one material (k, Sigma0, foundation, nu) and one
numerics (settings + fingerprint + solver version) and a grid of runs indexed by
``b_a0``, ``a_a0``, ``rate``, ``protocol`` (the trapezoid parameters ``delta0``,
``delta_load``, ``rate_load``, ``dwell`` are coordinates along ``protocol``).  Time series
follow the CF "incomplete multidimensional array" representation: the sample dimension
is ``time``, ``t`` and ``delta`` are coordinates along it (CF ``coordinates``), and a run
shorter than the longest is padded with NaN.  The file layout (format 2: checksums,
chunking) is :mod:`.ncfile`; data/README.md and docs/store.md describe it.

Durability (what a SIGKILL can cost)
------------------------------------
* The store file is only ever replaced whole: a new file is written next to it
  (``<store>.tmp-<pid>``), fsync'ed and moved over the old one with ``os.replace`` (atomic
  on POSIX), keeping the old file's mode and group.  Symlinks are resolved first (the link
  keeps pointing at the updated file; one lock and one journal per real file).  At any
  instant the path holds either the old or the new complete file.
* Every finished run is first appended to the *journal* ``<store>.journal`` (one
  crc32-checked frame per run written with one ``write()``, 0.05 ms; ``fdatasync`` at most
  once a second; see :mod:`.journal`).  A kill in the middle of an append leaves a torn
  last entry, which fails its check and is dropped; a damaged entry in the middle costs
  only itself (the reader resynchronises on the next frame marker) and is reported.
* **Merges are amortised**: a merge (the atomic rewrite of the file with the journaled
  runs, then the journal's deletion) costs O(store), so :meth:`Store.flush` merges only
  when the journal holds at least CONSOLIDATE_FRACTION of the file's runs (or the store
  has at most SMALL_STORE runs, or a sweep ends and the merge is cheap); otherwise it only
  makes the journal durable.  Each run is thus rewritten at most ~(1 + 1/fraction) times
  whatever the store's size: adding a run costs O(1) amortised.  ``xr.open_dataset(path)``
  shows the runs up to the last merge; :func:`open_store` shows the journaled ones too.
* So a SIGKILL loses at most the runs in flight (computed but not yet journaled), and the
  next sweep on the store merges what the journal holds.

Concurrency: a writer holds an exclusive ``fcntl.flock`` on ``<store>.lock`` for the whole
sweep (the OS releases it when the process dies, so a SIGKILL leaves no stale lock);
readers need no lock: they read the journal first, then the file, through descriptors that
keep what they opened even if a merge replaces it.

Corruption is never silent: every variable carries an HDF5 fletcher32 checksum, every run
a crc32 of its series, the metadata a manifest of digests, the numerics their fingerprint
(see :mod:`.ncfile`); a check that fails is a :class:`StoreError` naming the file and
what failed, and such a store is refused, never half-read.

Nothing read from a file is evaluated as code: attributes are plain strings and numbers,
structured ones (numerics, material, extra run attributes) are JSON.
"""
from __future__ import annotations

import contextlib
import glob
import json
import math
import os
import stat
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..physics.protocol import Trapezoid
from ..schema import (COORDS, IDENTITY_ATTRS, PROTOCOL_COORDS, RUN_DIMS, RUN_INFO,  # noqa: F401
                      SAMPLE_DIMS, STATUS_DETACHED, STATUS_FAILED, STATUS_MEANINGS,
                      STATUS_MISSING, STATUS_NAMES, STATUS_NOT_DETACHED, TIME_COORDS,
                      attrs_of, count_status, match_index, now_iso, status_code)
from .journal import (JournalContents, JournalRun, _JournalFile, _frame, _run_header,  # noqa: F401
                      _JHEAD, _U64, damage_text, encode_entry, encode_grid, encode_note,
                      journal_path, journal_report, read_journal, rewrite_without_damage)
from .lock import StoreLock  # noqa: F401
from .ncfile import (FileSource, UnverifiedStoreWarning, check_file, write_atomic,  # noqa: F401
                     write_file)
from .records import (_INFO, _RENAME, _UNRENAME, FORMAT_ATTR, FORMAT_VERSION, Grid,  # noqa: F401
                      RunRecord, StoreError, StoreLocked, StoreMeta, _jsonable, _same,
                      git_commit, numerics_fingerprint, package_version)
from .view import RecordSource, View, file_and_journal


class JournalDamageWarning(UserWarning):
    """A store's journal has damaged entries: their runs are lost (computed again by the
    next sweep); the intact entries are kept."""


def _warn_damage(path, jc, what):
    warnings.warn(f"store {path}: journal {journal_path(path)}: {damage_text(jc)}; the "
                  f"{len(jc.entries)} intact runs are {what}, the damaged ones are missing "
                  f"(the next sweep computes them again)", JournalDamageWarning, stacklevel=3)


# --------------------------------------------------------------------------------------
# the writer


class Store:
    """A store being written: its identity, grid, the file's runs (read when merged) and
    the pending runs (journaled or in memory); written by :meth:`flush` (one writer).

    Use as ``Store.open_or_create(path, meta)`` under a :class:`StoreLock`.
    """

    #: seconds between fdatasync of the journal (group commit).  A SIGKILL loses nothing
    #: that was written (the kernel keeps it); a power cut / OS crash may lose the entries
    #: of the last SYNC_INTERVAL seconds, never the store file (fsync'ed before rename).
    SYNC_INTERVAL = 1.0
    #: a store of at most this many runs is merged at every flush (a rewrite is cheap)
    SMALL_STORE = 256
    #: otherwise a flush merges once the pending runs are this fraction of the file's runs
    CONSOLIDATE_FRACTION = 0.25
    #: the end of a sweep (a flush with a note) merges if the rewrite is estimated to take
    #: at most max(FINAL_SECONDS, FINAL_SHARE x the time since the store was opened)
    FINAL_SECONDS = 1.0
    FINAL_SHARE = 0.05
    #: estimated seconds per run of a merge before one was measured in this process
    REWRITE_COST = 1.5e-3

    def __init__(self, path, meta: StoreMeta):
        self.path = os.fspath(path)
        self.real = os.path.realpath(self.path)
        self.meta = meta
        self.grid = Grid()
        self.base: FileSource | None = None
        self.records: dict = {}          # pending runs (not in the file): key -> record
        self.var_specs: dict = {}        # run variable -> (dims, nc type, attrs)
        self.journaled = 0               # journal entries not yet merged
        self._jfd = None                 # the journal, open for appending
        self._jread = None               # ... and for reading journaled runs back
        self._jsize = 0
        self._synced = 0.0
        self._unjournaled: set = set()
        self._notes: list = []           # history lines not yet in the file
        self._notes_journaled = 0
        self._grid_durable = Grid()      # the grid in the file + journal
        self.dirty = False
        self.write_seconds = 0.0         # time spent writing (journal + merges)
        self.merges = 0
        self.rewritten_runs = 0          # runs written by merges (the amortised work)
        self._cost_per_run = None
        self._opened = time.monotonic()

    # ---- opening
    @classmethod
    def load(cls, path) -> "Store":
        """The store at ``path`` (its grid and per-run variables; the series stay in the
        file until a merge copies them).  Its whole-file checksum is checked first (files
        up to ``ncfile.VERIFY_AT_OPEN_BYTES``; a merge checks every run it copies)."""
        from .ncfile import VERIFY_AT_OPEN_BYTES
        real = os.path.realpath(os.fspath(path))
        base = FileSource(path, check_sum=os.path.getsize(real) <= VERIFY_AT_OPEN_BYTES)
        st = cls(path, base.meta)
        st._set_base(base)
        return st

    def _set_base(self, base: FileSource):
        if self.base is not None and self.base is not base:
            self.base.close()
        self.base = base
        self.grid = self.grid.union_with(base.grid) if self.grid.shape != (0, 0, 0, 0) \
            else base.grid.copy()
        for sname, (dims, typ, attrs) in base.specs.items():
            self.var_specs.setdefault(_UNRENAME.get(sname, sname), (dims, typ, dict(attrs)))
        self._grid_durable = self._grid_durable.union_with(base.grid)

    @classmethod
    def open_or_create(cls, path, meta: StoreMeta) -> "Store":
        """The store at ``path`` checked against ``meta`` (StoreError saying what differs),
        or a new empty one.  Journaled runs of an interrupted sweep are taken in (a damaged
        journal entry is skipped with a warning)."""
        path = os.fspath(path)
        real = os.path.realpath(path)
        # torn temporary files left by a killed writer (we hold the lock: nobody writes)
        for tmp in glob.glob(glob.escape(real) + ".tmp-*") + glob.glob(
                glob.escape(real) + ".journal.tmp-*"):
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if os.path.exists(real):
            st = cls.load(path)
            diff = st.meta.differences(meta)
            if diff:
                st.base.close()
                raise StoreError(f"store {path} holds another material or numerics than "
                                 f"asked: " + "; ".join(diff) + ". Use another store file.")
            if math.isnan(st.meta.nu) and not math.isnan(meta.nu):
                st.meta.nu = meta.nu
            for k, v in meta.others.items():      # identity attributes the store lacked
                st.meta.others.setdefault(k, v)
        else:
            st = cls(path, meta)
            st.meta.created = now_iso()
        st.replay_journal()
        return st

    def replay_journal(self, entries=None, truncate=True):
        """Take the journal (or ``entries`` from :func:`read_journal`) in as pending runs;
        with ``truncate`` (the writer, under the lock) cut off a torn last entry and
        rewrite a damaged journal without its damaged entries (kept as
        ``<journal>.damaged``)."""
        jc = read_journal(self.path, load=False) if entries is None else entries
        if not isinstance(jc, JournalContents):           # ([(meta, rec)], good)
            jc = JournalContents(list(jc[0]), jc[1], [])
        for meta, obj in list(jc.entries) + list(jc.grids) + list(jc.notes):
            diff = self.meta.differences(meta)
            if diff:
                raise StoreError(f"journal {journal_path(self.path)} of store {self.path} "
                                 f"holds runs made with other settings: " + "; ".join(diff)
                                 + "; move it away to go on")
        for _, g in jc.grids:
            self.add_grid(g.b_a0, g.a_a0, g.rate, g.protocols)
        for _, note in jc.notes:
            self._notes.append(note)
        self._notes_journaled = len(self._notes)
        for _, rec in jc.entries:
            self.add_run(rec, journaled=True)
            self.journaled += 1
        self.journaled += len(jc.grids) + len(jc.notes)
        self._grid_durable = self._grid_durable.union_with(self.grid)
        jp = journal_path(self.path)
        if jc.damaged:
            _warn_damage(self.path, jc, "kept" if truncate else "included")
            if truncate:
                rewrite_without_damage(self.path, jc, mode=self._file_mode())
        elif truncate and os.path.exists(jp) and os.path.getsize(jp) > jc.good:
            os.truncate(jp, jc.good)

    # ---- contents
    def add_grid(self, b_a0=(), a_a0=(), rate=(), protocols=()):
        if self.grid.add(b_a0, a_a0, rate, protocols):
            self.dirty = True

    def key(self, b_a0, a_a0, rate, protocol_name) -> tuple:
        g = self.grid
        return (g.snap("b_a0", b_a0), g.snap("a_a0", a_a0), g.snap("rate", rate), protocol_name)

    def status(self, key) -> int:
        r = self.records.get(key)
        if r is not None:
            return r.status
        if self.base is not None:
            idx = self.base.grid.index(key)
            if idx is not None:
                return int(self.base.status[idx])
        return STATUS_MISSING

    @property
    def n_runs(self) -> int:
        """Runs in the store (file and pending)."""
        n = len(self.records)
        if self.base is not None:
            n += self.base.n_runs - sum(
                1 for k in self.records
                if (i := self.base.grid.index(k)) is not None and self.base.present[i])
        return n

    def check_run(self, rec: RunRecord):
        """Refuse a run of another material or numerics than the store's."""
        m = self.meta
        g = rec.globals
        bad = [f"{n}: store {getattr(m, n)!r}, run {g[n]!r}" for n in ("k", "Sigma0", "foundation")
               if n in g and not _same(getattr(m, n), g[n])]
        if "nu" in g and not math.isnan(m.nu) and not _same(m.nu, g["nu"]):
            bad.append(f"nu: store {m.nu!r}, run {g['nu']!r}")
        for n in ("numerics_fingerprint", "solver_version"):
            if n in rec.info and rec.info[n] != getattr(m, n):
                bad.append(f"{n}: store {getattr(m, n)!r}, run {rec.info[n]!r}")
        if m.material and "material" in g and g["material"] != m.material:
            bad.append(f"material: store {m.material}, run {g['material']}")
        if bad:
            raise StoreError(f"run {rec.key} does not belong in store {self.path}: "
                             + "; ".join(bad))

    def add_run(self, rec: RunRecord, journaled=False):
        """Put a finished run in the store (grid extended if needed); it is pending until a
        :meth:`flush` merges it (durable once :meth:`journal` wrote it)."""
        self.check_run(rec)
        if not self.meta.material and rec.globals.get("material"):
            self.meta.material = str(rec.globals["material"])
        if math.isnan(self.meta.nu) and "nu" in rec.globals:
            nu = float(rec.globals["nu"])
            if not math.isnan(nu):
                self.meta.nu = nu
        self.add_grid([rec.b_a0], [rec.a_a0], [rec.rate], [rec.protocol])
        rec.b_a0 = self.grid.snap("b_a0", rec.b_a0)
        rec.a_a0 = self.grid.snap("a_a0", rec.a_a0)
        rec.rate = self.grid.snap("rate", rec.rate)
        for name, (dims, typ) in rec.specs().items():
            spec = self.var_specs.get(name)
            if spec is None:
                self.var_specs[name] = (dims, typ, dict(rec.var_attrs.get(name, {})))
            elif spec[0] != dims or (spec[1] is str) != (typ is str) or (
                    spec[1] is not str and np.dtype(spec[1]) != np.dtype(typ)):
                raise StoreError(f"run {rec.key}: variable {name!r} is {dims}/{typ} but the "
                                 f"store has {spec[0]}/{spec[1]}")
        self.records[rec.key] = rec
        if journaled:
            self._unjournaled.discard(rec.key)
        else:
            self._unjournaled.add(rec.key)
        self.dirty = True

    # ---- writing
    def _file_mode(self):
        try:
            return stat.S_IMODE(os.stat(self.real).st_mode) & 0o666
        except FileNotFoundError:
            return None

    def _append(self, entry: bytes) -> int:
        """Append one frame to the journal; returns its offset."""
        if self._jfd is None:
            jp = journal_path(self.path)
            self._jfd = os.open(jp, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
            mode = self._file_mode()
            if mode is not None:          # the journal holds the store's data: its mode
                with contextlib.suppress(OSError):
                    os.fchmod(self._jfd, mode)
                    os.fchown(self._jfd, -1, os.stat(self.real).st_gid)
            self._jsize = os.fstat(self._jfd).st_size
            self._synced = time.monotonic()
            self._jread = _JournalFile(jp)
        offset = self._jsize
        view = memoryview(entry)
        while view:
            view = view[os.write(self._jfd, view):]
        self._jsize += len(entry)
        if time.monotonic() - self._synced >= self.SYNC_INTERVAL:
            os.fdatasync(self._jfd)
            self._synced = time.monotonic()
        return offset

    def journal(self, rec: RunRecord):
        """Make a finished run durable at once: append it to the journal (one write(),
        0.05 ms; fdatasync at most every SYNC_INTERVAL s).  Call only under the lock.  The
        run's arrays then live in the journal, not in memory."""
        t0 = time.perf_counter()
        header, blobs = _run_header(rec, self.meta)
        entry = _frame(header, blobs)
        offset = self._append(entry)
        _, n, crc = _JHEAD.unpack_from(entry, 0)
        (hlen,) = _U64.unpack_from(entry, _JHEAD.size)
        if self.records.get(rec.key) is rec:
            ref = JournalRun({**header, "_hlen": hlen}, self._jread, offset + _JHEAD.size, n,
                             crc)
            ref.b_a0, ref.a_a0, ref.rate, ref.protocol = rec.b_a0, rec.a_a0, rec.rate, rec.protocol
            self.records[rec.key] = ref
        self._unjournaled.discard(rec.key)
        self.journaled += 1
        self.write_seconds += time.perf_counter() - t0

    def close(self):
        """Close the journal (fdatasync'ed) and the file (a flush first if anything is
        pending: :meth:`flush`).  The pending runs stay readable (from the journal)."""
        if self._jfd is not None:
            with contextlib.suppress(OSError):
                os.fdatasync(self._jfd)
            os.close(self._jfd)
            self._jfd = None

    def __del__(self):
        with contextlib.suppress(Exception):
            if self._jfd is not None:
                os.close(self._jfd)
                self._jfd = None

    def _should_merge(self, final) -> bool:
        if self.base is None or not os.path.exists(self.real):
            return True
        n_new = len(self.records)
        changed = n_new or self._notes[self._notes_journaled:] or \
            self.grid.shape != self._grid_durable.shape or self.journaled
        if not changed:
            return False
        n_base = self.base.n_runs
        if n_base + n_new <= self.SMALL_STORE:
            return True
        if n_new >= self.CONSOLIDATE_FRACTION * n_base:
            return True
        if final:
            cost = (n_base + n_new) * (self._cost_per_run or self.REWRITE_COST)
            return cost <= max(self.FINAL_SECONDS,
                               self.FINAL_SHARE * (time.monotonic() - self._opened))
        return False

    def flush(self, note=None, merge=None):
        """Make everything durable; merge the journal into the file when that is worth it
        (see the module docstring; ``merge=True``/``False`` forces the choice).  A flush
        with a ``note`` (a line for the history) is the end of a sweep."""
        t0 = time.perf_counter()
        if note:
            self._notes.append(f"{now_iso()} {note} (adhesion_db {package_version()}, git "
                               f"{git_commit()})")
        if merge is None:
            merge = self._should_merge(final=note is not None)
        if merge:
            self._merge()
        else:
            self._make_durable()
        self.write_seconds += time.perf_counter() - t0

    def _make_durable(self):
        """Journal what is not (runs added without journal(), a grid extension, notes)."""
        for key in list(self._unjournaled):
            rec = self.records.get(key)
            if rec is not None:
                self.journal(rec)
        if self.grid.shape != self._grid_durable.shape or any(
                getattr(self.grid, d) != getattr(self._grid_durable, d) for d in Grid.DIMS) \
                or self.grid.names != self._grid_durable.names:
            self._append(encode_grid(self.grid, self.meta))
            self.journaled += 1
            self._grid_durable = self.grid.copy()
        for note in self._notes[self._notes_journaled:]:
            self._append(encode_note(note, self.meta))
            self.journaled += 1
        self._notes_journaled = len(self._notes)
        if self._jfd is not None:
            os.fdatasync(self._jfd)
            self._synced = time.monotonic()
        self.dirty = False

    def _view(self) -> View:
        sources = []
        if self.records:
            sources.append(RecordSource(self.records, name=f"pending runs of {self.path}"))
        if self.base is not None:
            sources.append(self.base)
        return View(sources, grid=self.grid)

    def _attrs(self):
        history = "\n".join([self.meta.history] + self._notes).strip()
        return {**StoreMeta(**{**self.meta.__dict__, "history": history}).to_attrs()}

    def _merge(self):
        """Rewrite the file atomically with the file's and the pending runs, then drop
        the journal."""
        t0 = time.perf_counter()
        view = self._view()
        n = int(view.present.sum())
        write_atomic(self.real, view, self._attrs())
        # the journal's runs are in the file now (a kill before the unlink leaves entries
        # identical to stored runs: taking them in again changes nothing)
        self.meta.history = "\n".join([self.meta.history] + self._notes).strip()
        self._notes, self._notes_journaled = [], 0
        base = FileSource(self.real, name=self.path)
        self.records = {}
        self._unjournaled.clear()
        self._set_base(base)
        self.grid = base.grid.copy()
        self._grid_durable = base.grid.copy()
        if self._jfd is not None:
            os.close(self._jfd)
            self._jfd = None
        if self._jread is not None:
            self._jread.close()
            self._jread = None
        with contextlib.suppress(FileNotFoundError):
            os.unlink(journal_path(self.path))
        self.journaled = 0
        self.dirty = False
        self.merges += 1
        self.rewritten_runs += n
        if n:
            self._cost_per_run = (time.perf_counter() - t0) / n

    def to_dataset(self, chunks=None):
        """The store as :func:`open_store` shows it (file + pending runs), read lazily."""
        return self._view().dataset(chunks)


# --------------------------------------------------------------------------------------
# public reading


def open_store(path, chunks=None, verify="auto"):
    """The sweep stored at ``path`` as an ``xarray.Dataset``, read lazily.

    The same Dataset as ``xr.open_dataset(path)`` (dims b_a0, a_a0, rate, protocol, time;
    t and delta coordinates along time) plus the runs still in the journal.  The series
    are read when used (nothing is padded in memory until asked for): ``chunks=None``
    reads on indexing, ``chunks="auto"`` or ``{}`` gives dask arrays in blocks of the
    file's chunks (a dict overrides dims).  The file stays open (and keeps what it was
    even if a sweep merges into it) until ``ds.close()`` or the Dataset is collected.

    Every value read is checked: opening checks the metadata and every per-run variable
    (the manifest), every chunk read is checked by HDF5 (fletcher32) and every run read
    whole by its crc32, so a corrupted store raises a StoreError naming the file, the
    variable (and the run), never gives NaN or another run's numbers.  ``verify``: True
    checks the whole-file crc32 at open, before the netCDF library reads a byte (so a
    corrupted store is refused before anything is used, and a damaged HDF5 structure
    cannot hang or crash the library); "auto" (default) does so for files of at most
    ``ncfile.VERIFY_AT_OPEN_BYTES`` (1 GiB, ~1 s) and checks larger ones run by run as
    they are read; False never reads ahead.  A file verified once in this process is not
    read again while unchanged.  Raises FileNotFoundError, or StoreError naming the file (and
    variable) if it is truncated, corrupted, altered or not an adhesion_db store.  A
    damaged journal entry is skipped with a :class:`JournalDamageWarning`.
    """
    path = os.fspath(path)
    if not os.path.exists(os.path.realpath(path)):
        raise FileNotFoundError(f"no store at {path}")
    sources, jc, grid = file_and_journal(path, verify=verify)
    if jc.damaged:
        _warn_damage(path, jc, "included")
    return View(sources, grid=grid, attrs=_reader_attrs(sources, jc)).dataset(chunks)


def _reader_attrs(sources, jc):
    base = sources[-1]
    attrs = dict(base.attrs)
    if jc.notes:
        attrs["history"] = "\n".join([str(attrs.get("history", ""))]
                                     + [n for _, n in jc.notes]).strip()
    for _, rec in jc.entries:
        g = rec.globals
        if not attrs.get("material") and g.get("material"):
            attrs["material"] = str(g["material"])
        if "nu" in g and math.isnan(float(attrs.get("nu", math.nan))) and not math.isnan(
                float(g["nu"])):
            attrs["nu"] = float(g["nu"])
    return attrs


_MERGE_IDENTITY = IDENTITY_ATTRS + ("numerics_fingerprint", "solver_version")
_PROVENANCE = ("created", "updated", "version", "git_commit", "history", "fields")


def _expand(paths):
    if isinstance(paths, (str, os.PathLike)):
        p = os.fspath(paths)
        if os.path.isdir(p):
            found = sorted(glob.glob(os.path.join(glob.escape(p), "*.nc")))
            if not found:
                raise FileNotFoundError(f"open_stores: no *.nc store in the folder {p}")
            return found
        return [p]
    out = [os.fspath(p) for p in paths]
    if not out:
        raise ValueError("open_stores: no store given (a folder or a list of paths)")
    return out


def _identity_value(attrs, name):
    v = attrs.get(name)
    if name == "geometry" and v is None:
        return "plane"                 # a store without the attribute is of the strip
    if name == "material" and v:
        with contextlib.suppress(TypeError, ValueError):
            return json.loads(str(v))
    if name in ("k", "Sigma0", "nu"):
        with contextlib.suppress(TypeError, ValueError):
            return float(v)
    return v


def open_stores(paths, chunks=None, verify="auto"):
    """The stores of one material and numerics merged into one Dataset.

    ``paths``: a folder (its ``*.nc``, in name order) or a list of store paths.  The grid
    is the union of the stores' grids, the ``time`` (and snapshot/x) dims the longest of
    them (shorter runs padded with NaN), and a grid point held by several stores is taken
    from the first that holds it (a failed run gives way to a finished one).  Read lazily
    as :func:`open_store` (``chunks``, ``verify``).  StoreError naming the attribute and
    the files if the stores differ in material (k, Sigma0, foundation, nu, material) or
    numerics (numerics, fingerprint, solver version).
    """
    files = _expand(paths)
    all_sources, grids, journals = [], [], []
    try:
        for p in files:
            sources, jc, g = file_and_journal(p, verify=verify)
            all_sources.append(sources)
            grids.append(g)
            journals.append(jc)
            if jc.damaged:
                _warn_damage(p, jc, "included")
        first = all_sources[0][-1].attrs
        for p, sources in zip(files[1:], all_sources[1:]):
            a = sources[-1].attrs
            for name in _MERGE_IDENTITY:
                x, y = _identity_value(first, name), _identity_value(a, name)
                same = _same(x, y) if isinstance(x, float) else x == y
                if not same:
                    raise StoreError(f"open_stores: the stores are of different materials or "
                                     f"numerics: {name} is {_jsonable(first.get(name))!r} in "
                                     f"{files[0]} but {_jsonable(a.get(name))!r} in {p}")
        grid = grids[0]
        for p, g in zip(files[1:], grids[1:]):
            grid = grid.union_with(g, f"open_stores: {p}: ")
        attrs = _reader_attrs(all_sources[0], journals[0])
        for name in _PROVENANCE:
            if any(s[-1].attrs.get(name) != first.get(name) for s in all_sources[1:]):
                attrs.pop(name, None)
        attrs["source_stores"] = json.dumps(files)
        view = View([s for sources in all_sources for s in sources], grid=grid, attrs=attrs)
    except BaseException:
        for sources in all_sources:
            for s in sources:
                s.close()
        raise
    return view.dataset(chunks)


def get_run(ds, b_a0, a_a0, rate, protocol="T2"):
    """One run of a store Dataset in the layout ``simulate`` returns (adhesion_db.schema).

    The values are matched by :func:`adhesion_db.schema.match_index` (6.48 selects a stored
    6.485).  Series are cut to the run's length, integer variables get back their dtype,
    the fields' x / snapshot become dimension coordinates again, the per-run scalars and
    parameters are 0-d, and the attributes are the store's identity plus the run's own.
    KeyError if the run is not in the store.
    """
    import xarray as xr
    if isinstance(protocol, Trapezoid):
        protocol = protocol.name
    sel = {d: match_index(ds[d].values, v, d) for d, v in
           (("b_a0", b_a0), ("a_a0", a_a0), ("rate", rate), ("protocol", protocol))}
    r = ds.isel(sel)
    if int(r["status"]) == STATUS_MISSING:
        raise KeyError(f"run b_a0={b_a0}, a_a0={a_a0}, rate={rate}, protocol={protocol} is "
                       f"missing from the store")
    n = {d: int(r[f"n_{d}"]) for d in SAMPLE_DIMS if f"n_{d}" in r}
    r = r.isel({d: slice(0, n.get(d, 0)) for d in SAMPLE_DIMS if d in r.dims})
    out = {}
    for name, v in r.variables.items():
        if name in ("extra_attrs", "detached") or name.startswith("n_") and name[2:] in SAMPLE_DIMS:
            continue
        vals = v.values
        dt = v.encoding.get("dtype")
        if dt is not None and np.dtype(dt).kind in "iub" and vals.dtype.kind == "f":
            vals = vals.astype(dt)
        elif vals.dtype.kind in "OU":
            vals = vals.astype(str) if vals.ndim else np.asarray(str(vals.item()), dtype=object)
        attrs = {k: a for k, a in v.attrs.items() if k != "coordinates"}
        out[_UNRENAME.get(name, name)] = (v.dims, vals, attrs)
    coord_names = set(r.coords) | set(TIME_COORDS) | set(_RENAME)
    run = xr.Dataset({k: v for k, v in out.items() if k not in coord_names},
                     coords={k: v for k, v in out.items() if k in coord_names})
    run.attrs = {k: ds.attrs[k] for k in IDENTITY_ATTRS if k in ds.attrs}
    run.attrs.update(title="adhesion_db run: flat punch pulled off an adhesive "
                     "viscoelastic layer", Conventions="CF-1.8", featureType="timeSeries")
    if "extra_attrs" in r and str(r["extra_attrs"].values):
        run.attrs.update(json.loads(str(r["extra_attrs"].values)))
    return run


# --------------------------------------------------------------------------------------
# checking and maintenance


@dataclass
class VerifyReport:
    """What :func:`verify_store` found (``adhesion-db info --verify``)."""

    path: str
    ok: bool = True
    problems: list = field(default_factory=list)
    format: int | None = None
    checksums: bool = False
    runs: int = 0                    # runs in the file
    runs_verified: int = 0           # ... whose checksums held
    journal_good: int = 0            # intact journal entries
    journal_damaged: int = 0         # damaged journal entries
    journal_runs: int = 0            # runs in the journal (not yet merged)
    journal_damage: list = field(default_factory=list)   # [(offset, bytes, reason)]

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def verify_store(path, deep=False) -> VerifyReport:
    """Check the store at ``path`` (file and journal) without raising: the report lists
    each problem (file, variable, what failed).  The whole-file crc32 is checked first
    (before the netCDF library reads the file); ``deep`` (or a file without that
    checksum) also reads every chunk and checks every run's crc32 and padding."""
    path = os.fspath(path)
    rep = VerifyReport(path=path)
    try:
        src = FileSource(path, check_sum=True)
    except (StoreError, FileNotFoundError) as e:
        rep.problems.append(str(e))
    else:
        try:
            rep.format = src.version
            rep.checksums = src.version >= 2
            rep.runs = src.n_runs
            if deep or not src.has_trailer:
                rep.runs_verified = src.verify(problems=rep.problems)
            else:
                rep.runs_verified = src.n_runs
        finally:
            src.close()
    try:
        jc = read_journal(path, load=False)
    except StoreError as e:
        rep.problems.append(str(e))
    else:
        rep.journal_good = len(jc.frames)
        rep.journal_runs = len(jc.entries)
        rep.journal_damaged = len(jc.damaged)
        rep.journal_damage = list(jc.damaged)
        if jc.damaged:
            rep.problems.append(f"journal {journal_path(path)}: {damage_text(jc)}")
        for _, rec in jc.entries:
            rec._jf.close()
    rep.ok = not rep.problems
    return rep


def consolidate_store(path, lock_timeout=None, keep_provenance=False, note=None):
    """Merge the journal into the file now and rewrite it in the current format (under the
    lock).  ``keep_provenance`` keeps the ``version``, ``git_commit``, ``created`` and
    ``updated`` attributes of the file (a format conversion, not a new computation) and
    adds ``note`` to its history.  Returns the :class:`VerifyReport` of the result."""
    path = os.fspath(path)
    with StoreLock(path, timeout=lock_timeout):
        base = FileSource(path, check_sum=True)
        old = dict(base.attrs)
        st = Store(path, base.meta)
        st._set_base(base)
        st.replay_journal()
        if note:
            st._notes.append(f"{now_iso()} {note} (adhesion_db {package_version()}, git "
                             f"{git_commit()})")
        if keep_provenance:
            attrs = st._attrs()
            for k in ("version", "git_commit", "created", "updated"):
                if k in old:
                    attrs[k] = old[k]
            view = st._view()
            write_atomic(st.real, view, attrs)
            st.base.close()
            with contextlib.suppress(FileNotFoundError):
                os.unlink(journal_path(path))
        else:
            st.flush(merge=True)
            st.base.close()
        st.close()
    return verify_store(path)


__all__ = ["Store", "StoreMeta", "StoreLock", "StoreLocked", "StoreError", "RunRecord",
           "open_store", "open_stores", "get_run", "read_journal", "journal_report",
           "verify_store", "consolidate_store", "VerifyReport", "JournalDamageWarning",
           "UnverifiedStoreWarning", "journal_path", "encode_entry", "FORMAT_VERSION",
           "STATUS_MISSING", "STATUS_DETACHED", "STATUS_NOT_DETACHED", "STATUS_FAILED",
           "STATUS_NAMES"]
