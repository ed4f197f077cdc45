"""Build the FMUs with pythonfmu, reproducibly, and check them.

``build_fmu("AUVPlant", "fmus")`` writes ``fmus/AUVPlant.fmu``. Each FMU bundles:

* ``resources/<Model>.py``: a generated entry module that pythonfmu imports by name. Before importing the
  slave it checks that any of our packages already loaded in the process (by another FMU, or by the host)
  are byte-identical to this FMU's copy: pythonfmu FMUs share one interpreter, so the first import of a
  package name wins, and a silent mix of versions would be worse than a clear error.
* ``resources/<package>/``: the core packages the slave needs (``.py`` and data files only).
* ``resources/pythonfmu/`` and ``binaries/``: pythonfmu's runtime, as ``pythonfmu build`` lays it out.

The build is deterministic: zip entries sorted with a fixed timestamp, no generation date, and a GUID derived
from the FMU's contents. Rebuilding unchanged sources gives the same bytes, so a committed FMU only changes in
git when its sources do; :func:`stale_entries` compares a shipped FMU with a fresh build.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import shutil
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

#: Files of a package that are bundled into an FMU (sources and data; never caches).
BUNDLED_SUFFIXES = (".py", ".toml", ".json")
_ZIP_DATE = (2020, 1, 1, 0, 0, 0)


class BuildError(RuntimeError):
    """An FMU could not be built, or the built FMU does not validate."""


@dataclass(frozen=True)
class FmuSpec:
    """What goes into one FMU: its slave class and the packages it imports."""

    model: str
    slave: str  # "package.module:Class"
    packages: tuple[str, ...]

    @property
    def module(self) -> str:
        return self.slave.split(":")[0]


FMUS: dict[str, FmuSpec] = {
    "AUVPlant": FmuSpec("AUVPlant", "auvsim_vehicle.fmu_slave:AUVPlant", ("auvsim_fmi", "auvsim_vehicle")),
    "OceanCurrent": FmuSpec(
        "OceanCurrent", "auvsim_current.fmu_slave:OceanCurrent", ("auvsim_fmi", "auvsim_vehicle", "auvsim_current")
    ),
    "FuzzySMC": FmuSpec(
        "FuzzySMC", "auvsim_control.fmu_slave:FuzzySMC", ("auvsim_fmi", "auvsim_vehicle", "auvsim_control")
    ),
}

_ENTRY_TEMPLATE = '''\
"""Entry module of the {model} FMU, written by `auv-cosim build`; pythonfmu imports it by name.

pythonfmu FMUs in one process share one Python interpreter, so a package imported by an earlier FMU (or by
the host) is reused here. This module checks that any such package is byte-identical to this FMU's own copy.
"""
import hashlib
import os
import sys

# pythonfmu 0.7.0 re-executes this module's code in every fmi2Instantiate and then releases one reference to
# this module's globals dict that it never owned (a borrowed reference from PyModule_GetDict). Unbalanced, the
# dict is freed after a few instantiations and the host crashes. Each execution of this line keeps one
# reference, which balances the extra release.
globals().setdefault("_GLOBALS_REFS", []).append(globals())

_HERE = os.path.dirname(os.path.abspath(__file__))
_PACKAGES = {packages!r}
_SUFFIXES = {suffixes!r}


def _digest(folder):
    h = hashlib.sha256()
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith(_SUFFIXES):
                path = os.path.join(root, name)
                h.update(os.path.relpath(path, folder).replace(os.sep, "/").encode() + b"\\0")
                with open(path, "rb") as f:
                    h.update(f.read())
    return h.hexdigest()


def _check_loaded_packages():
    for name in _PACKAGES:
        module = sys.modules.get(name)
        if module is None or getattr(module, "__file__", None) is None:
            continue
        loaded = os.path.dirname(os.path.abspath(module.__file__))
        mine = os.path.join(_HERE, name)
        if os.path.normcase(loaded) != os.path.normcase(mine) and _digest(loaded) != _digest(mine):
            raise ImportError(
                "{model} FMU: package %r is already loaded in this process from %s, and it differs from this "
                "FMU's copy in %s. pythonfmu FMUs share one interpreter: load FMUs built from the same sources, "
                "or run this FMU in its own process." % (name, loaded, mine)
            )


_check_loaded_packages()

from {module} import {cls}  # noqa: E402
'''


def entry_module_text(spec: FmuSpec) -> str:
    module, cls = spec.slave.split(":")
    return _ENTRY_TEMPLATE.format(
        model=spec.model, packages=spec.packages, suffixes=BUNDLED_SUFFIXES, module=module, cls=cls
    )


def package_dir(name: str) -> Path:
    """Folder of an importable package (the source tree for an editable install)."""
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"package {name!r} is not importable: install the project first (pip install -e .)")
    return Path(list(spec.submodule_search_locations)[0])


def package_files(name: str) -> dict[str, Path]:
    """``{"resources/<package>/<relative path>": source path}`` for the bundled files of a package."""
    root = package_dir(name)
    out = {}
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.suffix in BUNDLED_SUFFIXES and "__pycache__" not in path.parts:
            out[f"resources/{name}/{path.relative_to(root).as_posix()}"] = path
    return out


def build_fmu(model: str | FmuSpec, dest: str | Path, validate: bool = True) -> Path:
    """Build one FMU (``AUVPlant``, ``OceanCurrent``, ``FuzzySMC``, or any :class:`FmuSpec`) into the folder
    ``dest``; return its path."""
    from pythonfmu.builder import FmuBuilder

    if isinstance(model, FmuSpec):
        spec, model = model, model.model
    elif model in FMUS:
        spec = FMUS[model]
    else:
        raise BuildError(f"unknown FMU {model!r}; known FMUs are {sorted(FMUS)}")
    # Import the slave from the installed packages first: otherwise pythonfmu's builder would import them from
    # the temporary copy, which is gone after the build.
    importlib.import_module(spec.module)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"auvcosim_{model}_") as tmp:
        tmp = Path(tmp)
        src = tmp / "src"
        src.mkdir()
        entry = src / f"{model}.py"
        entry.write_text(entry_module_text(spec), encoding="utf-8")
        project = []
        for name in spec.packages:
            target = src / name
            for arc, path in package_files(name).items():
                out = target / arc.split("/", 2)[2]
                out.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(path, out)
            project.append(target)
        raw_dir = tmp / "raw"
        sys.modules.pop(model, None)
        try:
            raw = FmuBuilder.build_FMU(
                entry,
                dest=raw_dir,
                project_files=project,
                canGetAndSetFMUstate=True,
                canSerializeFMUstate=True,
            )
        except Exception as exc:  # pythonfmu raises bare exceptions; say which FMU failed
            raise BuildError(f"pythonfmu could not build {model}: {type(exc).__name__}: {exc}") from exc
        finally:
            sys.modules.pop(model, None)
            while str(src) in sys.path:
                sys.path.remove(str(src))
        final = dest / f"{model}.fmu"
        _rewrite_deterministic(Path(raw), final)
    if validate:
        problems = validate_fmu(final)
        if problems:
            raise BuildError(f"{final} does not validate:\n" + "\n".join(f"  - {p}" for p in problems))
    return final


def build_all(dest: str | Path, models: list[str] | None = None) -> list[Path]:
    """Build the named FMUs (all by default) into ``dest``, then the paper's system as an SSP from the FMUs
    in ``dest``."""
    built = [build_fmu(m, dest) for m in (models or list(FMUS))]
    return built + [build_paper_ssp(dest)]


def build_paper_ssp(dest: str | Path) -> Path:
    """Write ``<dest>/AUVRegionTracking.ssp``: the paper's system over the FMUs found in ``dest``."""
    from .ssp import write_ssp
    from .system import paper_system

    dest = Path(dest)
    spec = paper_system()
    fmus = {c.source: dest / Path(c.source).name for c in spec.components}
    missing = [str(p) for p in fmus.values() if not p.is_file()]
    if missing:
        raise BuildError(f"cannot write the {spec.name} system: missing FMUs {missing}; build them first")
    return write_ssp(spec, fmus, dest / f"{spec.name}.ssp")


def validate_fmu(path: str | Path) -> list[str]:
    """Problems ``fmpy validate`` finds in an FMU (an empty list when it is clean)."""
    from fmpy.validation import validate_fmu as fmpy_validate

    return list(fmpy_validate(str(path)))


def _rewrite_deterministic(raw: Path, final: Path) -> None:
    """Copy ``raw`` to ``final`` with sorted entries, a fixed date, no generation time and a content GUID."""
    with zipfile.ZipFile(raw) as z:
        entries = {i.filename: z.read(i) for i in z.infolist() if not i.is_dir()}
    xml = entries.pop("modelDescription.xml").decode("utf-8")
    xml = re.sub(r'\s+generationDateAndTime="[^"]*"', "", xml)
    digest = hashlib.sha256()
    for name in sorted(entries):
        digest.update(name.encode() + b"\0" + entries[name])
    digest.update(re.sub(r'guid="[^"]*"', "", xml).encode())
    guid = str(uuid.UUID(bytes=digest.digest()[:16], version=4))
    xml = re.sub(r'guid="[^"]*"', f'guid="{{{guid}}}"', xml, count=1)
    entries["modelDescription.xml"] = xml.encode("utf-8")
    tmp = final.with_suffix(".fmu.part")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, entries[name])
    tmp.replace(final)


def stale_entries(shipped: str | Path, fresh: str | Path) -> list[str]:
    """Entries that differ between a shipped FMU and a fresh build of the same sources.

    Compares every bundled file byte for byte, and the model description with its GUID masked; an empty
    list means the shipped FMU is up to date.
    """

    def read(path: str | Path) -> dict[str, bytes]:
        with zipfile.ZipFile(path) as z:
            out = {i.filename: z.read(i) for i in z.infolist() if not i.is_dir()}
        out["modelDescription.xml"] = re.sub(rb'guid="[^"]*"', b'guid=""', out["modelDescription.xml"])
        return out

    a, b = read(shipped), read(fresh)
    problems = [f"{n}: only in the shipped FMU" for n in sorted(a.keys() - b.keys())]
    problems += [f"{n}: missing from the shipped FMU" for n in sorted(b.keys() - a.keys())]
    problems += [f"{n}: differs" for n in sorted(a.keys() & b.keys()) if a[n] != b[n]]
    return problems
