"""Compile a model of the Modelica library in `modelica/` into an FMI 2.0 FMU (Co-Simulation and
Model Exchange).

rumoca flattens the model and renders the project's own target (`fmu/target/`) over its
solve IR into a model kernel and a modelDescription.xml; gcc links the kernel with the
model-independent runtime (`fmu/runtime/`) into the FMU's shared library. A build is
skipped when a stamp of every input (sources, target, runtime, compiler versions) is
unchanged.

Binaries for other platforms come from `zig cc` (the PyPI package `ziglang`) on this one
machine: `win64` (a DLL for x86_64 Windows) and `darwin64` (one universal Mach-O library with
x86_64 and arm64 slices, joined here, since FMI 2.0 has a single darwin64 folder). FMI 2.0
has no folder for aarch64 Linux, so none is built.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from dct_cosim.folders import remove_dead_work_folders
from dct_cosim.plants.dependencies import add_output_dependencies, jacobian_pattern_source, kernel_constant
from dct_cosim.plants.fmi3 import build_description, description_from_fmi2
from dct_cosim.resources import BUILD_DIR, CACHE_VARIABLE, MODELICA_DIR, RUNTIME_DIR, TARGET_DIR

DEFAULT_MODEL = "DCT.Driveline"
RUMOCA_VERSION = "0.10.2"
# -O3 without fast-math (IEEE arithmetic), -fno-math-errno (sqrt one instruction: nothing reads
# errno); gcc and zig cc get the same flags (measured: docs/model.md, the integrator's settings)
OPTIMIZATION = ("-O3", "-fno-math-errno")
CFLAGS = (*OPTIMIZATION, "-std=c99", "-Wall", "-fPIC", "-shared")


@dataclass(frozen=True)
class FmiLayout:
    """What the FMI version decides in an FMU: its interface source and its platform folders."""

    version: int
    interface: str                                   # runtime source with the fmiN functions
    native: str                                      # folder of the C compiler's library (x86_64 Linux)
    cross: dict[str, tuple[tuple[str, ...], str]]    # other folders: zig targets (joined), library suffix
    subfolder: str                                   # of the build folder

    @property
    def platforms(self) -> tuple[str, ...]:
        return (self.native, *self.cross)

    @property
    def sources(self) -> tuple[str, ...]:
        return ("linear_algebra.c", "solver.c", "instance.c", self.interface)


# FMI 2.0 has one darwin64 folder (a universal library) and none for aarch64 Linux; FMI 3.0
# has a folder per architecture
LAYOUTS = {
    2: FmiLayout(2, "fmi2_interface.c", "linux64",
                 {"win64": (("x86_64-windows-gnu",), ".dll"),
                  "darwin64": (("x86_64-macos", "aarch64-macos"), ".dylib")},
                 ""),
    3: FmiLayout(3, "fmi3_interface.c", "x86_64-linux",
                 {"x86_64-windows": (("x86_64-windows-gnu",), ".dll"), "x86_64-darwin": (("x86_64-macos",), ".dylib"),
                  "aarch64-darwin": (("aarch64-macos",), ".dylib"), "aarch64-linux": (("aarch64-linux-gnu",), ".so")},
                 "fmi3"),
}


class BuildError(RuntimeError):
    """The FMU could not be built; the message says where and what to do."""


def add_member(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    """Add a file to an archive with a fixed date and mode: the same contents give the same
    archive, byte for byte."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, data)


def model_identifier(model: str) -> str:
    """FMI modelIdentifier of a Modelica class name: its last segment (DCT.Driveline -> Driveline)."""
    return model.rsplit(".", 1)[-1]


def model_source(model: str, modelica_dir: Path = MODELICA_DIR) -> Path:
    """The .mo file that holds a class of the library (one class per file)."""
    path = modelica_dir.joinpath(*model.split(".")).with_suffix(".mo")
    if not path.is_file():
        raise BuildError(f"model {model!r}: no file {path} (expected one class per file under {modelica_dir})")
    return path


def writable_folder(folder: Path) -> Path:
    """`folder`, made where it is missing, or a BuildError when it cannot be written (a read-only
    package or cache folder) that says how to build elsewhere."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise BuildError(f"cannot write the build folder {folder} ({error.strerror or error}): set "
                         f"{CACHE_VARIABLE} to a folder you can write (the FMU and the C stepper are built "
                         "there)") from error
    return folder


def _fmi_headers(version: int = 2) -> Path:
    try:
        import fmpy
    except ImportError as error:  # pragma: no cover - fmpy is a dependency
        raise BuildError("fmpy is not installed: pip install fmpy==0.3.32") from error
    headers = Path(fmpy.__file__).parent / "c-code"
    if not (headers / f"fmi{version}Functions.h").is_file():
        raise BuildError(f"FMI {version} headers not found in {headers} (expected fmpy 0.3.32)")
    return headers


def c_compiler() -> str:
    """The C compiler of the native libraries: $CC, else gcc."""
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found: install it (Debian: apt-get install gcc)")
    return cc


def _zig() -> list[str]:
    """The zig C compiler of the `ziglang` package, for the other platforms' binaries."""
    try:
        import ziglang  # noqa: F401
    except ImportError as error:
        raise BuildError("binaries for other platforms need zig: pip install ziglang==0.17.1") from error
    return [sys.executable, "-m", "ziglang", "cc"]


def _universal_macho(slices: list[Path], out: Path) -> None:
    """Join thin Mach-O libraries into one universal (fat) file, as lipo does: a big-endian
    header, one (cputype, cpusubtype, offset, size, align) entry per slice, slices page-aligned."""
    align = 14  # 16 KiB, what arm64 needs (and enough for x86_64)
    entries, blobs, offset = [], [], 4096
    for path in slices:
        data = path.read_bytes()
        cputype, cpusubtype = struct.unpack("<ii", data[4:12])
        offset = (offset + (1 << align) - 1) // (1 << align) * (1 << align)
        entries.append(struct.pack(">iiIII", cputype, cpusubtype, offset, len(data), align))
        blobs.append((offset, data))
        offset += len(data)
    image = bytearray(struct.pack(">II", 0xCAFEBABE, len(entries)) + b"".join(entries))
    for start, data in blobs:
        image.extend(b"\0" * (start - len(image)))
        image.extend(data)
    out.write_bytes(bytes(image))


def _cross_compile(targets: tuple[str, ...], sources: list[Path], includes: list[str], out: Path) -> None:
    """The FMU library for one platform folder with zig cc: one target, or several joined into
    a universal Mach-O library."""
    slices = []
    for target in targets:
        thin = out.with_name(f"{out.stem}-{target}{out.suffix}")
        pic = [] if "windows" in target else ["-fPIC"]
        libm = ["-lm"] if "linux" in target else []
        command = [*_zig(), "-target", target, *OPTIMIZATION, "-std=c99", "-shared", *pic, *includes,
                   *map(str, sources), "-o", str(thin), *libm]
        compiled = subprocess.run(command, capture_output=True, text=True, check=False)
        if compiled.returncode != 0:
            raise BuildError(f"zig cc for {target} failed:\n{compiled.stderr}")
        slices.append(thin)
    if len(slices) == 1:
        os.replace(slices[0], out)
    else:
        _universal_macho(slices, out)


def _rumoca():
    try:
        import rumoca
    except ImportError as error:
        raise BuildError(f"rumoca is not installed: pip install rumoca=={RUMOCA_VERSION}") from error
    if rumoca.version() != RUMOCA_VERSION:
        raise BuildError(f"rumoca {rumoca.version()} found, {RUMOCA_VERSION} required: "
                         f"pip install rumoca=={RUMOCA_VERSION}")
    return rumoca


def _stamp(model: str, cc: str | None, modelica_dir: Path) -> str:
    """Two lines: a digest of the sources (model, target, runtime, rumoca, the build's own code)
    and one of the C compiler, so that an FMU built from unchanged sources is usable where no
    compiler is."""
    digest = hashlib.sha256()
    digest.update(f"{model}\nrumoca {RUMOCA_VERSION}\n{' '.join(CFLAGS)}\n".encode())
    for module in ("build.py", "dependencies.py", "fmi3.py"):
        digest.update(Path(__file__).with_name(module).read_bytes())
    for folder in (modelica_dir, TARGET_DIR, RUNTIME_DIR):
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                digest.update(str(path.relative_to(folder)).encode())
                digest.update(path.read_bytes())
    version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=False).stdout if cc else ""
    return digest.hexdigest() + "\n" + hashlib.sha256(version.encode()).hexdigest()


def _modelica_error(error: Exception, modelica_dir: Path) -> BuildError:
    """A BuildError that names the file and line: from the message, or by checking each file."""
    text = str(error)
    where = re.search(r"\[([^\]\s]+\.mo):(\d+):(\d+)\]", text)
    if where:
        path, line, column = where.groups()
        return BuildError(f"{path}:{line}:{column}: Modelica error\n{text}")
    rumoca = _rumoca()
    for path in sorted(modelica_dir.rglob("*.mo")):
        for diagnostic in rumoca.validate(str(path)):
            if diagnostic.level == "error" and diagnostic.line is not None:
                where = re.search(r"\[[^\]\s]+\.mo:(\d+):(\d+)\]", diagnostic.message)
                line, column = where.groups() if where else (diagnostic.line, diagnostic.column)
                return BuildError(f"{path}:{line}:{column}: Modelica error\n{diagnostic.message}")
    # rumoca names an unresolved reference without its place: find where it is written
    unresolved = re.search(r"unresolved (?:component )?reference: '([\w.\[\]]+)'", text)
    if unresolved:
        name = unresolved.group(1)
        pattern = re.compile(rf"(?<![\w.]){re.escape(name)}(?![\w])")
        for path in sorted(modelica_dir.rglob("*.mo")):
            for number, line in enumerate(path.read_text().splitlines(), start=1):
                code = line.split("//")[0]
                for match in pattern.finditer(code):
                    if code[:match.start()].count('"') % 2 == 0:  # not inside a description string
                        return BuildError(f"{path}:{number}:{match.start() + 1}: Modelica error: unresolved "
                                          f"reference '{name}'\n{text}")
    return BuildError(f"Modelica error: {text}")


def generate_sources(model: str, out_dir: Path, modelica_dir: Path = MODELICA_DIR) -> tuple[Path, Path]:
    """Render the target for `model` into out_dir; returns (model_kernel.c, modelDescription.xml)."""
    rumoca = _rumoca()
    session = rumoca.Session(roots=[str(modelica_dir)])
    try:
        compiled = session.load(str(model_source(model, modelica_dir)), model=model)
        result = compiled.codegen(str(TARGET_DIR))
    except rumoca.RumocaError as error:
        raise _modelica_error(error, modelica_dir) from error
    except RuntimeError as error:
        raise BuildError(f"rumoca could not render the target for {model}: {error}") from error
    files = {Path(item.path).name: item.content for item in result.files}
    kernel = out_dir / "model_kernel.c"
    description = out_dir / "modelDescription.xml"
    kernel.write_text(files["model_kernel.c"] + jacobian_pattern_source(files["model_kernel.c"]))
    description.write_text(add_output_dependencies(files["modelDescription.xml"].lstrip(), files["model_kernel.c"]))
    return kernel, description


def _intact(fmu_path: Path, native: str, identifier: str) -> bool:
    """Is `fmu_path` a readable zip with a modelDescription and the native binary?"""
    try:
        with zipfile.ZipFile(fmu_path) as archive:
            names = set(archive.namelist())
            archive.getinfo("modelDescription.xml")
    except (zipfile.BadZipFile, KeyError, OSError):
        return False
    return any(name.startswith(f"binaries/{native}/{identifier}.") for name in names)


def build_fmu(model: str = DEFAULT_MODEL, out_dir: Path | str | None = None, force: bool = False,
              modelica_dir: Path | str = MODELICA_DIR, platforms: tuple[str, ...] | None = None,
              fmi_version: int = 2) -> Path:
    """Build `model` into out_dir/<Identifier>.fmu unless an up-to-date one exists; returns its path.
    `fmi_version` 2 or 3 (default folder fmu/build, or fmu/build/fmi3); `platforms` names the
    binaries folders to fill: that of x86_64 Linux always (the C compiler), the others with zig."""
    if fmi_version not in LAYOUTS:
        raise BuildError(f"FMI version {fmi_version} is not supported (expected 2 or 3)")
    layout = LAYOUTS[fmi_version]
    platforms = tuple(platforms or (layout.native,))
    unknown = sorted(set(platforms) - set(layout.platforms))
    if unknown:
        raise BuildError(f"unknown FMI {fmi_version} platform {unknown[0]!r} "
                         f"(expected some of {', '.join(layout.platforms)})")
    extra = tuple(p for p in layout.cross if p in platforms)
    out_dir = Path(out_dir) if out_dir is not None else BUILD_DIR / layout.subfolder
    modelica_dir = Path(modelica_dir)
    identifier = model_identifier(model)
    fmu_path = out_dir / f"{identifier}.fmu"
    stamp_path = out_dir / f"{identifier}.stamp"
    model_source(model, modelica_dir)
    built = stamp_path.read_text() if fmu_path.is_file() and stamp_path.is_file() else None
    if built is not None and not _intact(fmu_path, layout.native, identifier):
        print(f"dct-cosim: {fmu_path} is damaged or not this build's (no readable modelDescription and "
              f"{layout.native} binary): building it again", file=sys.stderr)
        built = None
    try:
        cc = c_compiler()
    except BuildError:
        # no compiler here: an FMU built from these very sources is still good
        if not force and built is not None and built.split("\n")[0] == _stamp(model, None, modelica_dir).split("\n")[0]:
            return fmu_path
        raise
    headers = _fmi_headers(fmi_version)
    sources_stamp = _stamp(model, cc, modelica_dir) + f"\nFMI {fmi_version}"
    if built is not None and built.split("\n")[:3] == sources_stamp.split("\n"):
        # the same sources: an FMU that holds every asked platform (and maybe more) is up to date,
        # and one rebuilt for a platform it lacks keeps those it has
        has = set(built.split("\n")[3:])
        if not force and set(extra) <= has:
            return fmu_path
        extra = tuple(p for p in layout.cross if p in has | set(extra))
    stamp = sources_stamp + "".join(f"\n{p}" for p in extra)

    writable_folder(out_dir)
    remove_dead_work_folders(out_dir, f"{identifier}-")
    # the work folder is named after this process, so that a later build can tell a killed one's
    with tempfile.TemporaryDirectory(prefix=f"{identifier}-{os.getpid()}-", dir=out_dir) as work:
        work_dir = Path(work)
        kernel, description = generate_sources(model, work_dir, modelica_dir)
        guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"dct-cosim:{model}:{stamp}"))
        guid_header = work_dir / "model_guid.h"
        guid_header.write_text(f'/* Generated by dct-cosim build. */\n#define MODEL_GUID "{guid}"\n')
        xml = description.read_text()
        xml = xml.replace("@MODEL_IDENTIFIER@", identifier).replace("@MODEL_NAME@", model).replace("@GUID@", guid)
        members = [(kernel, "sources/model_kernel.c"), (guid_header, "sources/model_guid.h")]
        if fmi_version == 3:
            code = kernel.read_text()
            time_reference = sum(kernel_constant(code, name) for name in ("MODEL_NY", "MODEL_NP", "MODEL_NX"))
            xml = description_from_fmi2(xml, time_reference)
            build_xml = work_dir / "buildDescription.xml"
            build_xml.write_text(build_description(identifier, ["model_kernel.c", *layout.sources]))
            members.append((build_xml, "sources/buildDescription.xml"))
        description.write_text(xml)

        library = work_dir / "binaries" / layout.native / f"{identifier}.so"
        library.parent.mkdir(parents=True)
        sources = [kernel] + [RUNTIME_DIR / name for name in layout.sources]
        includes = [f"-I{work_dir}", f"-I{RUNTIME_DIR}", f"-I{headers}"]
        command = [cc, *CFLAGS, *includes, *map(str, sources), "-o", str(library), "-lm"]
        compiled = subprocess.run(command, capture_output=True, text=True, check=False)
        if compiled.returncode != 0:
            raise BuildError(f"C compilation of {identifier} failed:\n{compiled.stderr}")
        members += [(description, "modelDescription.xml"), (library, f"binaries/{layout.native}/{identifier}.so")]
        for platform in extra:
            targets, suffix = layout.cross[platform]
            other = work_dir / "binaries" / platform / f"{identifier}{suffix}"
            other.parent.mkdir(parents=True)
            _cross_compile(targets, sources, includes, other)
            members.append((other, f"binaries/{platform}/{identifier}{suffix}"))

        packed = work_dir / f"{identifier}.fmu"
        runtime = (*layout.sources, "linear_algebra.h", "solver.h", "instance.h", "model_kernel.h")
        members += [(RUNTIME_DIR / name, f"sources/{name}") for name in runtime]
        with zipfile.ZipFile(packed, "w") as archive:
            for source, name in sorted(members, key=lambda member: member[1]):
                add_member(archive, name, source.read_bytes(), executable=name.startswith("binaries/"))
        os.replace(packed, fmu_path)
    stamp_path.write_text(stamp)
    return fmu_path
