"""A private, verified on-disk cache of compiled CasADi functions.

:func:`plants.core.compile_function` turns a CasADi SX function into generated
C, compiles it once per machine and loads the shared library. Loading a shared
library runs its code, so the cache trusts nothing it did not write itself:

- the cache folder is created with mode 0700; a folder (or file) not owned by
  the current user, writable by group or others, or a symbolic link, is
  refused;
- each library is stored under a name that contains its SHA-256
  (``<name>_<key>-<sha16>.so``), and a pointer file ``<name>_<key>.sha256``
  records the full digest; the library's bytes are hashed and compared before
  every load;
- a mismatch, a missing or foreign file, or a load failure rebuilds the
  library; if that fails too the CasADi virtual machine evaluates the function.
  Each such event gives exactly one warning.

The libraries are compiled with :data:`CFLAGS`: ``-O3`` and flags that change
speed, never values (no ``-ffast-math``, no ``-march=native``, so a library is
valid on any machine of the same architecture, and ``-ffp-contract=off`` so that
no multiply-add is fused where the processor has FMA: the results are those of
CasADi's virtual machine). The compiler and the flags are part of each
library's key (:func:`build_key`).

Files are replaced atomically (``os.replace``) and never rewritten in place, so
a library already mapped by a running process is never truncated under it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["CFLAGS", "OPT_LEVELS", "CompileCacheWarning", "build_key", "cache_dir",
           "check_private", "flags",
           "load_or_build"]

#: Flags of every compiled library. ``-fno-semantic-interposition`` lets the
#: compiler inline the generated helpers (``casadi_sq``, ``casadi_fabs``, ...)
#: instead of calling them through the PLT; ``-fno-math-errno`` lets it emit the
#: square-root instruction without the errno fallback; ``-ffp-contract=off``
#: forbids fused multiply-adds (they would change results on FMA targets).
#: None of them is meant to change a value (no reassociation, no fast-math).
CFLAGS: tuple[str, ...] = ("-O3", "-fPIC", "-shared", "-fno-semantic-interposition",
                           "-fno-math-errno", "-ffp-contract=off")
#: Linked after the source: binds ``exp``/``pow`` to libm's current symbol
#: versions (not the compatibility wrappers an unlinked library falls back to).
LDLIBS: tuple[str, ...] = ("-lm",)
#: optimisation levels a library may be built at instead of CFLAGS' ``-O3`` (a large
#: generated function builds several times faster at ``-O1``)
OPT_LEVELS: tuple[str, ...] = ("-O1", "-O2", "-O3")


def flags(optimisation: str | None = None) -> tuple[str, ...]:
    """:data:`CFLAGS` with ``-O3`` replaced by ``optimisation`` (one of
    :data:`OPT_LEVELS`; None: :data:`CFLAGS` unchanged)."""
    if optimisation is None:
        return CFLAGS
    if optimisation not in OPT_LEVELS:
        from plants.errors import InputError

        raise InputError(f"optimisation = {optimisation!r}; expected one of {OPT_LEVELS}")
    return tuple(optimisation if f == "-O3" else f for f in CFLAGS)


class CompileCacheWarning(UserWarning):
    """The compile cache refused, rebuilt or could not build a library."""


def cache_dir() -> Path:
    """The cache folder: ``$WORKBENCH_CACHE``, else ``$XDG_CACHE_HOME/ship-workbench``,
    else ``~/.cache/ship-workbench``."""
    own = os.environ.get("WORKBENCH_CACHE")
    if own:
        return Path(own)
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "ship-workbench"


def _owner_problem(st: os.stat_result, what: str, path: Path) -> str | None:
    """Why a file or folder with status ``st`` is not private to this user, or None."""
    if st.st_uid != os.getuid():
        return f"{what} {path} is owned by uid {st.st_uid}, not by this user ({os.getuid()})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return (f"{what} {path} is writable by group or others "
                f"(mode {stat.S_IMODE(st.st_mode):o}); expected 0700 for the folder")
    return None


def check_private(folder: Path) -> str | None:
    """Create ``folder`` (mode 0700) if missing and check it is private.

    Parameters
    ----------
    folder : Path
        The cache folder.

    Returns
    -------
    str or None
        Why the folder is refused, or None when it is a real folder owned by
        this user and writable by nobody else.
    """
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = os.lstat(folder)
    except OSError as exc:
        return f"cache folder {folder} cannot be created ({exc})"
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        return f"cache folder {folder} is not a plain folder (symbolic link or file)"
    problem = _owner_problem(st, "cache folder", folder)
    if problem is None and stat.S_IMODE(st.st_mode) & 0o077:
        try:  # ours and not writable by others: tighten read access to 0700 as well
            os.chmod(folder, 0o700)
        except OSError:
            pass
    return problem


def _read_private(path: Path) -> bytes:
    """The bytes of a regular file owned by this user and writable only by it.

    Raises
    ------
    OSError
        Missing, a symbolic link, not a regular file, or not private.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise OSError(f"{path} is not a regular file")
        problem = _owner_problem(st, "file", path)
        if problem:
            raise OSError(problem)
        chunks = []
        while True:
            b = os.read(fd, 1 << 20)
            if not b:
                break
            chunks.append(b)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _verified(folder: Path, stem: str) -> Path:
    """The library recorded for ``stem`` after checking owner, mode and SHA-256.

    Raises
    ------
    FileNotFoundError
        Nothing recorded yet (first build).
    OSError
        Recorded but refused: foreign or writable file, malformed pointer,
        digest mismatch.
    """
    pointer = folder / f"{stem}.sha256"
    if not os.path.lexists(pointer):
        raise FileNotFoundError(pointer)
    text = _read_private(pointer).decode("ascii", "replace").strip()
    if len(text) != 64 or any(c not in "0123456789abcdef" for c in text):
        raise OSError(f"{pointer} does not hold a SHA-256 digest")
    lib = folder / f"{stem}-{text[:16]}.so"
    try:
        data = _read_private(lib)
    except FileNotFoundError:
        raise OSError(f"{lib}, recorded in {pointer.name}, is missing") from None
    digest = hashlib.sha256(data).hexdigest()
    if digest != text:
        raise OSError(f"{lib} has SHA-256 {digest[:16]}..., recorded {text[:16]}... "
                      "(truncated or replaced)")
    return lib


def _build(function: ca.Function, folder: Path, stem: str, cc: str,
           cflags: tuple[str, ...]) -> Path:
    """Generate, compile and record the library of ``function``; returns its path."""
    with tempfile.TemporaryDirectory(dir=folder) as tmp:  # created 0700
        cfile = f"{stem}.c"
        gen = ca.CodeGenerator(cfile, {"with_header": False})
        gen.add(function)
        gen.generate(tmp + os.sep)
        tmp_lib = Path(tmp) / "lib.so"
        subprocess.run([cc, *cflags, str(Path(tmp) / cfile), "-o", str(tmp_lib), *LDLIBS],
                       check=True, capture_output=True)
        os.chmod(tmp_lib, 0o700)
        digest = hashlib.sha256(tmp_lib.read_bytes()).hexdigest()
        lib = folder / f"{stem}-{digest[:16]}.so"
        tmp_ptr = Path(tmp) / "pointer"
        tmp_ptr.write_text(digest + "\n", encoding="ascii")
        os.chmod(tmp_ptr, 0o600)
        # library first, pointer second: a reader never sees a pointer to a missing file
        os.replace(tmp_lib, lib)
        os.replace(tmp_ptr, folder / f"{stem}.sha256")
    return lib


def build_key(key: str, cc: str, optimisation: str | None = None) -> str:
    """The key of a library: ``key`` of the function with the compiler and flags.

    Parameters
    ----------
    key : str
        Hex key of the function.
    cc : str
        Path of the C compiler.
    optimisation : str or None
        Optimisation level replacing ``-O3`` (:func:`flags`).

    Returns
    -------
    str
        20 hex digits; a change of compiler or of :data:`CFLAGS`/:data:`LDLIBS`
        gives a new key, so a library built otherwise is never loaded for it.
    """
    text = "\0".join([key, os.path.realpath(cc), *flags(optimisation), "|", *LDLIBS])
    return hashlib.sha256(text.encode()).hexdigest()[:20]


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, CompileCacheWarning, stacklevel=4)


def load_or_build(function: ca.Function, key: str,
                  optimisation: str | None = None) -> ca.Function:
    """The compiled, verified library of ``function``; ``function`` itself on failure.

    Parameters
    ----------
    function : casadi.Function
        An SX function.
    key : str
        Hex key of the function (hash of its serialisation and CasADi version).
    optimisation : str or None
        Optimisation level replacing ``-O3`` (:func:`flags`; part of the key).

    Returns
    -------
    casadi.Function
        ``casadi.external`` of the verified library, or ``function`` (CasADi's VM)
        when there is no C compiler or the cache cannot be used safely.
    """
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return function
    name = function.name()
    folder = cache_dir()
    problem = check_private(folder)
    if problem is not None:
        _warn_once(f"compile cache refused: {problem}; evaluating with CasADi's VM")
        return function
    stem = f"{name}_{build_key(key, cc, optimisation)}"
    reason = None
    try:
        return ca.external(name, str(_verified(folder, stem)))
    except FileNotFoundError:
        pass
    except (OSError, RuntimeError) as exc:
        reason = str(exc)
    try:
        lib = _build(function, folder, stem, cc, flags(optimisation))
        out = ca.external(name, str(lib))
    except (OSError, RuntimeError, subprocess.CalledProcessError) as exc:
        what = f"{reason}; rebuilding failed too" if reason else "could not compile"
        _warn_once(f"compile cache: {name}: {what} ({exc}); evaluating with CasADi's VM")
        return function
    if reason is not None:
        _warn_once(f"compile cache: {name}: {reason}; rebuilt")
    return out
