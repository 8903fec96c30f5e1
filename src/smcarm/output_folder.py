"""The output folder of a command: checked before anything runs, locked while in use,
keyed on what it holds, and its finished runs reused by a rerun.

One protocol for every command that writes a folder (run, compare, reproduce, sweep,
tune): `OutputFolder`. Layout written here (everything else is the commands' own)::

    .smcarm-folder.json   the manifest: the command, the scenario(s) and their key (a
                          hash of the resolved scenario TOML, any file it reads, and the
                          version), and ``files``, every file smcarm wrote into the
                          folder (paths relative to it)
    .smcarm.lock          the PID of the smcarm process using the folder; an
                          advisory lock (flock) held on it marks the folder in use,
                          so the lock of a process that died is free again

A folder smcarm did not make is not smcarm's: a command writes only into a new folder,
an empty one (hidden entries, names starting with ``.``, do not count: smcarm never
writes or removes such a name but its own two files and its temporaries) or one whose
manifest is of the same command. ``--overwrite`` and the clearing of stale figures
remove only files the manifest lists; a file someone else put in the folder stays.

Each run's files carry their own key (`run_key`: the resolved scenario, the run's
label and simulation setting, the package version) in the ``.npz`` metadata and
``.metrics.json``; `OutputFolder.reuse` loads a run only when that key matches,
never because a file of the right name exists.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import sys
import time
from pathlib import Path, PurePosixPath

from smcarm._io import atomic_text

MANIFEST = ".smcarm-folder.json"
LOCK = ".smcarm.lock"

def out_dir(text: str) -> Path:
    """``--out DIR`` as argparse reads it: a folder path; an empty one would be the working
    directory (argparse.ArgumentTypeError)."""
    import argparse
    if not text.strip() or "\0" in text:
        raise argparse.ArgumentTypeError(f"must be a folder path, got {text!r} (an empty "
                                         f"--out would write into the working directory)")
    return Path(text)


class OutputError(ValueError):
    """The output folder cannot be used; the message is one line for the user."""


def key_of(*parts) -> str:
    """A stable hash of JSON-ready parts (dicts sorted by key)."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def scenario_key(scenario, *, controllers: bool = True) -> str:
    """Key of a resolved scenario: its TOML (every default filled in, less the
    ``[outputs]`` table, which changes no number), the SHA-256 of each file it reads
    (`Scenario.files`: a changed URDF is another scenario) and the package version.

    ``controllers=False`` leaves the controllers out: the key of an output folder,
    which holds the runs of one plant, reference and simulation setting, whatever
    controllers a command picks (each run's own key names its controller)."""
    import tomli_w

    from smcarm import __version__
    data = {k: v for k, v in scenario.resolved().items()
            if k != "outputs" and (controllers or k != "controllers")}
    files = getattr(scenario, "files", None)  # the content of a URDF it reads
    return key_of(tomli_w.dumps(data), __version__, *([files] if files else []))


def run_key(scenario, label: str, setting: str, settings) -> str:
    """Key of one run: the resolved scenario less the other controllers (changing one
    controller's gains leaves the others' runs valid), this controller's resolved
    table, the run's label and setting name, the settings that actually run (after any
    output decimation), the package version and a digest of its source (an edited
    checkout never reuses a stale run)."""
    import tomli_w

    from smcarm._cache import source_digest
    own = tomli_w.dumps({"controller": scenario.resolved()["controllers"][label]})
    return key_of(scenario_key(scenario, controllers=False), own, label, setting,
                  settings.describe(), scenario.t_final, source_digest())


# -- checks before anything runs -------------------------------------------------------

#: Where a command writes without ``--out``: ``./smcarm-out/<name>``.
DEFAULT_ROOT = Path("smcarm-out")


def default_out(name: str) -> Path:
    """``smcarm-out/<name>``; ``name`` (made of scenario names and controller labels,
    which the schema checks) must be one folder name, so the folder is always under
    ``./smcarm-out/``."""
    if (not name or "/" in name or "\\" in name or "\0" in name or name.startswith(".")
            or len(name) > 255):
        raise OutputError(f"the default output folder would be {DEFAULT_ROOT}/{name!r}, which "
                          f"is not a folder name; give --out")
    return DEFAULT_ROOT / name


def check_folder(path) -> Path:
    """Make sure ``path`` is, or can become, a writable folder; create it.

    Raises `OutputError` naming the obstacle: a file where a folder must be, a
    folder that cannot be created, or one this process may not write into."""
    path = Path(path).expanduser()
    for parent in [path, *path.parents]:
        if parent.exists() and not parent.is_dir():
            where = "is a file" if parent == path else f"is under {parent}, which is a file"
            raise OutputError(f"--out {path} {where}, not a folder; choose another --out")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {path}: cannot create the folder ({_reason(exc)}); "
                          f"choose another --out") from None
    probe = path / f".smcarm-probe-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"--out {path}: cannot write into the folder ({_reason(exc)}); "
                          f"choose another --out") from None
    return path


def _reason(exc: OSError) -> str:
    return exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))


# -- the folder in use -----------------------------------------------------------------

class OutputFolder:
    """A checked, locked output folder holding one identity (`identity`).

    Use as a context manager. Entering refuses a folder smcarm did not make: one that
    exists, holds anything but hidden entries (names starting with ``.``) and has no
    manifest. It then checks the folder is writable, takes its lock (refused while
    another live process holds it, naming its PID) and compares the manifest with this
    command's identity: another command's or another scenario's folder is refused,
    unless ``overwrite`` (commands that offer ``--overwrite``), which first removes the
    files the manifest lists (`clear`), nothing else. ``identity["key"] = None`` leaves
    the scenario to the command's own store (a sweep's ``sweep.json``), checking only
    that the folder is this command's.

    Leaving (also on an error or Ctrl-C) records in the manifest every file this
    command wrote or replaced, and releases the lock; a folder it created and wrote
    nothing into (a refusal after entering) is removed again."""

    def __init__(self, path, identity: dict, *, overwrite: bool = False):
        self.path = Path(path).expanduser()
        self.identity = dict(identity)
        self.overwrite = overwrite
        self._lock = None
        self._created = False
        self._opened = False
        self._listed: set[str] = set()
        self._before: dict[str, tuple] = {}

    # entering and leaving
    def __enter__(self) -> "OutputFolder":
        refuse_foreign(self.path)  # before anything is written into it
        self._created = not self.path.exists()
        check_folder(self.path)
        self._lock = acquire_lock(self.path)
        try:
            self._check_identity()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self._lock is None:
            return
        now = None
        try:
            now = _files(self.path)
            if self._opened:  # refused before opening: the manifest stays as it was
                wrote = {p for p, stat in now.items() if self._before.get(p) != stat}
                self._listed = (self._listed & set(now)) | wrote
                self._write_manifest(open_=False)
        except OSError:
            pass  # the folder went away or cannot be written: nothing to record
        finally:
            release_lock(self._lock)
            self._lock = None
            self._opened = False
        if self._created and now == {}:  # refused before writing: leave no empty folder
            for name in (MANIFEST, LOCK):
                (self.path / name).unlink(missing_ok=True)
            try:
                self.path.rmdir()
            except OSError:
                pass

    def _write_manifest(self, open_: bool):
        data = {**self.identity, "files": sorted(self._listed)}
        if open_:
            data["open"] = {"pid": os.getpid(), "since_ns": time.time_ns()}
        atomic_text(self.path / MANIFEST, json.dumps(data, indent=1, sort_keys=True))

    def _check_identity(self):
        held = read_manifest(self.path)
        if held is None:
            refuse_foreign(self.path)  # a folder filled since the first look
        else:
            mine = held.get("command") == self.identity.get("command")
            same = mine and (self.identity.get("key") is None
                             or held.get("key") == self.identity.get("key"))
            self._listed = set(held["files"])
            session = held.get("open")
            if isinstance(session, dict) and isinstance(session.get("since_ns"), int):
                # an earlier command ended without recording its files (killed): what
                # was written since it opened the folder is its
                self._listed |= {p for p, stat in _files(self.path).items()
                                 if stat[1] >= session["since_ns"]}
            if not same:
                what = (f"the results of smcarm {held.get('command', '?')} "
                        f"{held.get('scenario', '?')}")
                if self.identity.get("key") is None or not self.overwrite:
                    hint = ("give another --out, or --overwrite to replace them"
                            if self.identity.get("key") is not None else "choose another --out")
                    why = ("another scenario or other settings" if mine else
                           f"not a {self.identity.get('command')} folder")
                    raise OutputError(f"--out {self.path} holds {what}, {why}; {hint}")
                self.clear()
        self._before = _files(self.path)
        self._write_manifest(open_=True)
        self._opened = True

    def listed(self) -> set[Path]:
        """The files smcarm wrote into the folder (as the manifest lists them)."""
        return {self.path / p for p in self._listed}

    def remove(self, paths) -> None:
        """Remove those of ``paths`` that smcarm wrote (listed); keep every other."""
        listed = self.listed()
        for path in paths:
            if Path(path) in listed and Path(path).is_file():
                Path(path).unlink()

    def clear(self):
        """Remove every file the manifest lists (and the folders this empties); nothing
        else: a file smcarm did not write stays."""
        self.remove(sorted(self.listed()))
        _prune(self.path, {(self.path / p).parent for p in self._listed})
        self._listed = set()

    # runs
    def run_path(self, *parts: str) -> Path:
        """``runs/<parts...>.npz``."""
        return self.path.joinpath("runs", *parts[:-1], f"{parts[-1]}.npz")

    def reusable(self, path: Path, key: str) -> bool:
        """Whether the run saved at ``path`` (``.npz`` and ``.metrics.json``) has ``key``."""
        from smcarm.simulation.result import saved_key
        return path.is_file() and saved_key(path) == key

    def reuse(self, path: Path, key: str):
        """The `Result` saved at ``path`` if its key is ``key``, else None."""
        from smcarm.simulation.result import Result

        if not self.reusable(path, key):
            return None
        try:
            return Result.load(path)
        except (OSError, ValueError, KeyError):
            return None


def refuse_foreign(path: Path) -> None:
    """Refuse (`OutputError`) an existing folder that holds anything but hidden entries
    and has no manifest: smcarm did not make it, so nothing in it is smcarm's."""
    path = Path(path)
    if not path.is_dir() or (path / MANIFEST).exists():
        return
    try:
        names = sorted(e.name for e in os.scandir(path) if not e.name.startswith("."))
    except OSError:
        return  # check_folder says why it cannot be used
    if names:
        shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
        raise OutputError(f"--out {path} already holds files smcarm did not write ({shown}); "
                          f"smcarm writes only into a new or empty folder, or one it made "
                          f"(with {MANIFEST}); choose another --out")


def read_manifest(root) -> dict | None:
    """The manifest of ``root`` (None if it has none), its ``files`` checked: relative
    paths inside the folder only (a manifest is data from the folder, not trusted)."""
    path = Path(root) / MANIFEST
    if not path.exists():
        return None
    try:
        held = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(held, dict):
            raise ValueError
    except (OSError, ValueError):
        raise OutputError(f"--out {root}: its {MANIFEST} cannot be read; choose another "
                          f"--out") from None
    files = held.get("files", [])
    files = files if isinstance(files, list) else []
    held["files"] = sorted({f for f in files if _inside(f)})
    return held


def listed_files(root) -> set[Path]:
    """The files the manifest of ``root`` lists (empty without one)."""
    try:
        held = read_manifest(root)
    except OutputError:
        return set()
    return {Path(root) / p for p in held["files"]} if held else set()


def remove_listed(paths, root) -> None:
    """Remove those of ``paths`` that the manifest of ``root`` lists; keep the others."""
    listed = listed_files(root)
    for path in paths:
        if Path(path) in listed and Path(path).is_file():
            Path(path).unlink()


def _inside(rel) -> bool:
    if not isinstance(rel, str) or not rel or "\0" in rel or "\\" in rel:
        return False
    p = PurePosixPath(rel)
    return not p.is_absolute() and ".." not in p.parts and not any(
        part.startswith(".") for part in p.parts)


def _files(root: Path) -> dict[str, tuple]:
    """Every regular file under ``root`` that is not hidden (no part of its path
    starts with ``.``), not following links: relative path -> (inode, mtime_ns, size)."""
    out = {}
    for top, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        for name in files:
            if name.startswith("."):
                continue
            full = os.path.join(top, name)
            try:
                st = os.lstat(full)
            except OSError:
                continue
            if stat.S_ISREG(st.st_mode):
                out[Path(full).relative_to(root).as_posix()] = (st.st_ino, st.st_mtime_ns,
                                                                st.st_size)
    return out


def _prune(root: Path, folders) -> None:
    """Remove the empty ones of ``folders`` (and their empty parents) below ``root``."""
    for folder in sorted(folders, key=lambda p: len(p.parts), reverse=True):
        while folder != root and root in folder.parents:
            try:
                folder.rmdir()
            except OSError:
                break
            folder = folder.parent


# -- the lock ----------------------------------------------------------------------------

def acquire_lock(folder: Path):
    """Take ``folder``'s lock file; refused (`OutputError`) while a live process holds it.

    The lock is an advisory ``flock`` on `LOCK`, released by the OS when its holder
    dies, so the lock of a crashed or killed run is taken over. The file holds the
    holder's PID for the message. Where ``flock`` does not exist, the PID alone
    decides: a lock whose PID is not running is stale and taken over."""
    path = Path(folder) / LOCK
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise OutputError(f"--out {folder}: cannot create its lock file ({_reason(exc)})") from None
    try:
        import fcntl
    except ImportError:  # no flock: the PID decides
        fcntl = None
    if fcntl is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            pid = _read_pid(fd)
            os.close(fd)
            raise OutputError(f"--out {folder} is in use by another smcarm command "
                              f"(PID {pid or '?'}); wait for it or choose another --out") from None
    else:
        pid = _read_pid(fd)
        if pid and pid != os.getpid() and _alive(pid):
            os.close(fd)
            raise OutputError(f"--out {folder} is in use by another smcarm command (PID {pid}); "
                              f"wait for it or choose another --out")
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def release_lock(fd) -> None:
    """Empty the lock file and release it (the file stays: removing it would let two
    processes lock two different files of the same name)."""
    try:
        os.ftruncate(fd, 0)
    finally:
        os.close(fd)


def _read_pid(fd) -> int | None:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        return int(os.read(fd, 64).decode().strip() or 0) or None
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return sys.platform != "win32"
    return True
