"""Provenance records and atomic file writes, shared by every artifact the bundle writes.

Every table, figure, checkpoint and report carries: the config that made it, its seeds, the
package versions, the git commit (and whether the tree was dirty), the code digest of the
library (:func:`code_digest`) and the UTC date.
Results are written to a temporary file in the target directory and renamed into place, so an
interrupted run never leaves a half-written file where a good one was.
"""

from __future__ import annotations

import ast
import contextlib
import datetime as _dt
import hashlib
import inspect
import json
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = (
    "invland",
    "numpy",
    "torch",
    "mujoco",
    "gymnasium",
    "stable-baselines3",
    "pandas",
    "pyarrow",
    "matplotlib",
    "seaborn",
    "papermill",
    "onnx",
    "onnxruntime",
    "ray",
    "evotorch",
)
_PACKAGE = Path(__file__).resolve().parent
_REPO = _PACKAGE.parent

# The layers of the contract in pyproject.toml [tool.importlinter], lowest first: a module may
# import only from its own layer and those before it, so what a layer computes depends only on
# the files of the layers up to it (a test checks this order against pyproject.toml).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("facts", "provenance", "extras", "schema"),
    ("sim",),
    ("envs",),
    ("learn",),
    ("eval", "hardware"),
    ("experiments",),
    ("report",),
    ("pipeline",),
    ("cli",),
)


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _git(*args: str) -> str | None:
    try:
        res = subprocess.run(["git", *args], cwd=_REPO, capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


#: Where the package keeps the policies the pipeline ships (relative to the package): outputs of
#: training, not source, so they are outside :func:`library_files` and every code digest.
SHIPPED_POLICIES = "learn/pretrained"

#: What the pipeline writes into the tree (its committed tables, figures, reports, README's
#: results block and the shipped policies): a change there does not make the code that wrote a
#: table uncommitted, so :func:`git_state` leaves these out of ``git_dirty``. Otherwise the first
#: committed file a run rewrites (the paper profile's ``ship`` step rewrites the shipped policies
#: halfway through) would mark every later table dirty.
OUTPUT_PATHS = ("data", "figures", "reports", "README.md", f"invland_lib/{SHIPPED_POLICIES}")


def git_state() -> dict[str, Any]:
    """The commit and whether any tracked file outside :data:`OUTPUT_PATHS` differs from it."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no", "--", ".", *(f":(exclude){p}" for p in OUTPUT_PATHS))
    return {"git_commit": commit or "unknown", "git_dirty": bool(status) if status is not None else None}


def utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _layer_of(rel: Path) -> str | None:
    """The layer module a library file belongs to (``sim`` for sim/model.py), None for others."""
    top = rel.parts[0] if len(rel.parts) > 1 else rel.stem
    return top if any(top in names for names in LAYERS) else None


def library_files(upto: str | None = None, root: str | os.PathLike[str] | None = None) -> list[Path]:
    """The library's source files (code, configs, templates, facts) that layer ``upto`` depends on.

    ``upto=None`` gives every file of the package. Otherwise the files of ``upto``'s layer and
    those below it, plus every file outside the known layers (``__init__.py``, a new module):
    those might be imported by anything. ``root`` is the package directory (default: this one).
    Caches (``__pycache__``, ``*.pyc``), hidden files and the shipped policies
    (:data:`SHIPPED_POLICIES`, which training writes) are left out.
    """
    pkg = Path(root) if root is not None else _PACKAGE
    allowed: set[str] | None = None
    if upto is not None:
        names = [n for layer in LAYERS for n in layer]
        if upto not in names:
            raise ValueError(f"upto must be one of {names} or None, got {upto!r}")
        allowed = set()
        for layer in LAYERS:
            allowed.update(layer)
            if upto in layer:
                break
    out = []
    for path in sorted(pkg.rglob("*")):
        rel = path.relative_to(pkg)
        if not path.is_file() or "__pycache__" in rel.parts or path.suffix == ".pyc":
            continue
        if any(part.startswith(".") for part in rel.parts) or rel.as_posix().startswith(SHIPPED_POLICIES + "/"):
            continue
        layer = _layer_of(rel)
        if allowed is None or layer is None or layer in allowed:
            out.append(path)
    return out


_FILE_HASHES: dict[tuple[str, int, int], str] = {}


def _cached_sha256(path: Path) -> str:
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _FILE_HASHES:
        _FILE_HASHES[key] = sha256_file(path)
    return _FILE_HASHES[key]


def code_digest(
    upto: str | None = None,
    extra: Sequence[str | os.PathLike[str]] = (),
    root: str | os.PathLike[str] | None = None,
) -> str:
    """A 16-hex-digit digest of the library source that a layer's results depend on.

    Covers the files :func:`library_files` lists (every ``*.py``, the training configs, the
    report templates and the facts of the package, or those of ``upto``'s layer and below) and
    any ``extra`` files (a notebook, a profile file), by relative path and content: editing,
    adding, renaming or removing one changes the digest. Caches keyed on it (training runs,
    sweeps, notebook runs) therefore follow the code.
    """
    pkg = Path(root) if root is not None else _PACKAGE
    return _files_digest(library_files(upto, pkg), pkg, extra)


def _files_digest(
    paths: Iterable[Path], pkg: Path, extra: Sequence[str | os.PathLike[str]] = (), more: str = ""
) -> str:
    """16 hex digits of the files' paths (relative to ``pkg``) and contents, ``extra`` files by name
    and content, and ``more`` text."""
    h = hashlib.sha256()
    for path in paths:
        h.update(f"{path.relative_to(pkg).as_posix()}\0{_cached_sha256(path)}\n".encode())
    for path in extra:
        path = Path(path)
        h.update(f"extra:{path.name}\0{_cached_sha256(path)}\n".encode())
    h.update(more.encode())
    return h.hexdigest()[:16]


# ------------------------------------------------------------------------------ per-module digests
def _module_file(name: str, pkg: Path) -> Path | None:
    """The file of library module ``name`` (``invland_lib.report.figures``) under ``pkg``, if any."""
    parts = name.split(".")
    if parts[0] != pkg.name:
        return None
    base = pkg.joinpath(*parts[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imported_names(nodes: Iterable[ast.AST], module: str, is_package: bool, top_level: bool) -> set[str]:
    """The absolute module names the import statements among ``nodes`` name (relative ones resolved).

    ``top_level``: only statements that run when the module is imported (not those in a function).
    ``from a.b import c`` gives ``a.b`` and ``a.b.c`` (the caller keeps those that are modules).
    """
    out: set[str] = set()
    todo = list(nodes)
    while todo:
        node = todo.pop()
        if top_level and isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            continue
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = module.split(".") if is_package else module.split(".")[:-1]
                here = here[: len(here) - (node.level - 1)]
                base = ".".join(here + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{alias.name}" for alias in node.names)
        todo.extend(ast.iter_child_nodes(node))
    return out


def _data_files(source: str, folder: Path) -> list[Path]:
    """The non-Python files of ``folder`` that a module there names in a string (``"configs"``,
    ``"profiles.yaml"``, ``"templates"``): what it reads besides code. Subpackages are left to
    their own modules."""
    strings = " ".join(
        n.value for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Constant) and isinstance(n.value, str)
    )
    out = []
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder)
        if not path.is_file() or path.suffix in (".py", ".pyc") or "__pycache__" in rel.parts:
            continue
        if any(part.startswith(".") for part in rel.parts) or (folder / rel.parts[0] / "__init__.py").exists():
            continue
        if rel.parts[0] in strings:
            out.append(path)
    return out


def module_files(modules: Iterable[str], root: str | os.PathLike[str] | None = None) -> list[Path]:
    """The library files that importing ``modules`` runs or reads, sorted.

    Each module's file; the ``__init__.py`` of every package above it; every library module it
    imports at its top level, transitively (an import inside a function runs only when that
    function is called, so it is left out: :func:`function_digest` follows those of one
    function); and the data files a module names (:func:`_data_files`). Names outside the
    package (numpy, a missing module) are ignored. ``root`` is the package directory.
    """
    pkg = Path(root) if root is not None else _PACKAGE
    seen: set[Path] = set()
    todo = list(modules)
    while todo:
        name = todo.pop()
        parts = name.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)) if parts[0] == pkg.name)
        path = _module_file(name, pkg)
        if path is None or path in seen:
            continue
        seen.add(path)
        data_files, imports = _module_info(path, name)
        seen.update(data_files)
        todo.extend(imports)
    return sorted(seen)


_MODULE_INFO: dict[tuple[str, str, int, int], tuple[list[Path], set[str]]] = {}


def _module_info(path: Path, name: str) -> tuple[list[Path], set[str]]:
    """(data files, top-level imports) of module ``name`` at ``path``, cached on its mtime and size."""
    st = path.stat()
    key = (str(path), name, st.st_mtime_ns, st.st_size)
    if key not in _MODULE_INFO:
        source = path.read_text()
        imports = _imported_names(ast.parse(source).body, name, path.name == "__init__.py", top_level=True)
        _MODULE_INFO[key] = (_data_files(source, path.parent), imports)
    return _MODULE_INFO[key]


def module_digest(
    modules: Iterable[str], extra: Sequence[str | os.PathLike[str]] = (), root: str | os.PathLike[str] | None = None
) -> str:
    """A 16-hex-digit digest of the files :func:`module_files` lists for ``modules`` (and of
    ``extra`` files): a workflow step keyed on it reruns when the code it imports changes, and
    not when another module does (an edit to ``report/figures.py`` leaves the training and sweep
    steps' digests as they were)."""
    pkg = Path(root) if root is not None else _PACKAGE
    return _files_digest(module_files(modules, pkg), pkg, extra)


def function_digest(fn: Callable[..., Any], root: str | os.PathLike[str] | None = None) -> str:
    """A 16-hex-digit digest of what calling ``fn`` runs from the library.

    The source of ``fn`` and of the functions of its own module that it names (transitively),
    and :func:`module_digest` of the library modules those import, inside their bodies or at
    their module's top level. The rest of ``fn``'s module does not count: an edit to one step
    of a module of steps reruns that step only.
    """
    module = sys.modules[fn.__module__]
    pkg = Path(root) if root is not None else _PACKAGE
    mod_tree = ast.parse(inspect.getsource(module))
    names = _imported_names(mod_tree.body, module.__name__, hasattr(module, "__path__"), top_level=True)
    sources: dict[str, str] = {}
    todo = [fn]
    while todo:
        f = todo.pop()
        if f.__qualname__ in sources:
            continue
        src = inspect.getsource(f)
        sources[f.__qualname__] = src
        tree = ast.parse(src.strip() if not src.startswith((" ", "\t")) else f"if True:\n{src}")
        names |= _imported_names([tree], module.__name__, hasattr(module, "__path__"), top_level=False)
        for node in ast.walk(tree):
            obj = getattr(module, node.id, None) if isinstance(node, ast.Name) else None
            if inspect.isfunction(obj) and obj.__module__ == module.__name__:
                todo.append(obj)
    own = _module_file(module.__name__, pkg)
    files = [p for p in module_files(sorted(names), pkg) if p != own]
    defs = "".join(f"def:{name}\0{hashlib.sha256(src.encode()).hexdigest()}\n" for name, src in sorted(sources.items()))
    return _files_digest(files, pkg, more=defs)


def notebook_modules(path: str | os.PathLike[str]) -> list[str]:
    """The library modules a notebook's code cells import (IPython magics and shell lines skipped)."""
    nb = json.loads(Path(path).read_text())
    out: set[str] = set()
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "code":
            continue
        src = "".join(cell.get("source", []))
        src = "\n".join(line for line in src.splitlines() if not line.lstrip().startswith(("%", "!")))
        out |= _imported_names([ast.parse(src)], "__main__", False, top_level=False)
    return sorted(n for n in out if n.split(".")[0] == _PACKAGE.name)


def describe_change(old: Any, new: Any, prefix: str = "") -> str:
    """What differs between two JSON-able records, for cache messages.

    ``"code_digest changed: 1a2b -> 3c4d; trials changed: 10 -> 30"``; long values are named,
    not shown.
    Empty when the records are equal.
    """
    if old == new:
        return ""
    if isinstance(old, dict) and isinstance(new, dict):
        parts = []
        for key in sorted(set(old) | set(new), key=str):
            if key not in old:
                parts.append(f"{prefix}{key} added")
            elif key not in new:
                parts.append(f"{prefix}{key} removed")
            else:
                sub = describe_change(old[key], new[key], f"{prefix}{key}.")
                if sub:
                    parts.append(sub)
        return "; ".join(parts)
    name = prefix[:-1] if prefix.endswith(".") else prefix or "value"
    a, b = json.dumps(old, default=str), json.dumps(new, default=str)
    if len(a) + len(b) <= 60:
        return f"{name} changed: {a.strip(chr(34))} -> {b.strip(chr(34))}"
    return f"{name} changed"


def cpu_model() -> str:
    """The processor's name (Linux: /proc/cpuinfo's "model name"; elsewhere what platform knows)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def host_record() -> dict[str, Any]:
    """The machine an artifact was made on. Training is bit-identical from run to run on one
    machine, but PyTorch picks its vector kernels by CPU (``torch_cpu_capability``), and kernels
    that round differently send SAC down another path; so the CPU belongs in the record. The
    torch entry is there only once torch is imported (this module does not import it)."""
    host: dict[str, Any] = {"cpus": os.cpu_count(), "machine": platform.machine(), "cpu_model": cpu_model()}
    torch = sys.modules.get("torch")
    if torch is not None:
        host["torch_cpu_capability"] = str(torch.backends.cpu.get_cpu_capability())
    return host


def provenance(config: Any = None, seeds: Any = None, **extra: Any) -> dict[str, Any]:
    """A JSON-able record of what made an artifact (with the library's :func:`code_digest`)."""
    record: dict[str, Any] = {
        "date_utc": utc_now(),
        **git_state(),
        "code_digest": code_digest(),
        "versions": package_versions(),
        "host": host_record(),
    }
    if config is not None:
        record["config"] = config
    if seeds is not None:
        record["seeds"] = seeds
    record.update(extra)
    return record


def sha256_file(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds.

    ``suffix`` keeps a file extension on the temporary name for writers that insist on one
    (SB3 appends ``.zip``, matplotlib picks the format from it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or ".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> Path:
    return write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "item"):
        return obj.item()
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def write_parquet_atomic(df, path: str | os.PathLike[str], prov: dict[str, Any] | None = None) -> Path:
    """Write a DataFrame as parquet with the provenance record in the file's metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if prov is not None:
        meta = dict(table.schema.metadata or {})
        meta[b"invland_provenance"] = json.dumps(prov, default=_json_default).encode()
        table = table.replace_schema_metadata(meta)
    with atomic_path(path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp)
    return Path(path)


def read_parquet_provenance(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(b"invland_provenance")
    return json.loads(raw) if raw else None
