"""The FMU for the platforms users have: linux64 with gcc, win64 and a universal darwin64 with
zig cc. The Windows DLL is run under Wine by a small C harness and must replay recorded inputs
as the Linux library does; the macOS library cannot run here, so its format and exports are
checked."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import HARNESS_DIR, missing, module_or_skip
from fmpy import read_model_description

from dct_cosim.contract import INPUTS
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.plants.build import LAYOUTS, _fmi_headers, build_fmu
from dct_cosim.resources import SCENARIO_DIR

pytestmark = pytest.mark.fmu  # every test here builds (or sets out to build) an FMU from the Modelica source

HARNESS = HARNESS_DIR / "fmi2_replay.c"
SIGNALS = ["engine_speed", "clutch_input_speed", "hollow_shaft_speed", "vehicle_speed", "clutch1_torque",
           "clutch2_torque"]


def _needs(tool: str) -> str:
    found = shutil.which(tool)
    if found is None:
        missing(f"{tool} is not installed", f"apt-get install {'wine64' if tool == 'wine' else tool}")
    return found


def _macho_exports(data: bytes) -> list[set[str]]:
    """Defined external symbols of each slice of a (universal) Mach-O file."""
    magic = struct.unpack(">I", data[:4])[0]
    if magic == 0xCAFEBABE:
        count = struct.unpack(">I", data[4:8])[0]
        slices = [struct.unpack(">iiIII", data[8 + 20 * i: 28 + 20 * i]) for i in range(count)]
        return [_macho_exports(data[offset:offset + size])[0] for _, _, offset, size, _ in slices]
    assert struct.unpack("<I", data[:4])[0] == 0xFEEDFACF, "not a 64-bit Mach-O"
    ncmds = struct.unpack("<I", data[16:20])[0]
    position, names = 32, set()
    for _ in range(ncmds):
        command, size = struct.unpack("<II", data[position:position + 8])
        if command == 0x2:  # LC_SYMTAB
            symoff, nsyms, stroff, _ = struct.unpack("<IIII", data[position + 8:position + 24])
            for i in range(nsyms):
                strx, kind, _, _, _ = struct.unpack("<IBBHQ", data[symoff + 16 * i: symoff + 16 * i + 16])
                if kind & 0x01 and kind & 0x0E == 0x0E:  # external, defined in a section
                    end = data.index(b"\0", stroff + strx)
                    names.add(data[stroff + strx:end].decode())
        position += size
    return [names]


@pytest.fixture(scope="module")
def fmu_everywhere(tmp_path_factory):
    module_or_skip("ziglang", "pip install ziglang==0.17.1")
    out = tmp_path_factory.mktemp("platforms")
    path = build_fmu(out_dir=out, platforms=LAYOUTS[2].platforms)
    folder = out / "extracted"
    with zipfile.ZipFile(path) as archive:
        archive.extractall(folder)
    return path, folder


def test_an_fmu_with_more_platforms_than_asked_is_up_to_date(fmu_everywhere):
    path, _ = fmu_everywhere
    before = path.stat().st_mtime_ns
    assert build_fmu(out_dir=path.parent) == path and path.stat().st_mtime_ns == before  # linux64 alone: covered
    assert build_fmu(out_dir=path.parent, platforms=("linux64", "win64")) == path
    assert path.stat().st_mtime_ns == before
    with zipfile.ZipFile(path) as archive:
        assert "binaries/win64/Driveline.dll" in archive.namelist()


def test_the_fmu_holds_a_library_for_each_platform(fmu_everywhere):
    _, folder = fmu_everywhere
    linux = folder / "binaries" / "linux64" / "Driveline.so"
    exported = subprocess.run([_needs("nm"), "-D", "--defined-only", str(linux)], capture_output=True, text=True,
                              check=True).stdout
    functions = {line.split()[-1] for line in exported.splitlines() if line.split()[-1].startswith("fmi2")}
    assert len(functions) >= 40
    dll = (folder / "binaries" / "win64" / "Driveline.dll").read_bytes()
    assert dll[:2] == b"MZ" and b"PE\0\0" in dll[:512]
    assert all(name.encode() in dll for name in functions)  # named in the DLL's export table
    slices = _macho_exports((folder / "binaries" / "darwin64" / "Driveline.dylib").read_bytes())
    assert len(slices) == 2  # x86_64 and arm64 in one universal library
    for names in slices:
        assert {f"_{name}" for name in functions} <= names


def _compile(compiler: list[str], out: Path) -> Path:
    command = [*compiler, "-O2", "-std=c99", f"-I{_fmi_headers()}", str(HARNESS), "-o", str(out)]
    subprocess.run(command, check=True, capture_output=True, text=True)
    return out


def test_the_windows_dll_under_wine_replays_like_the_linux_library(fmu_everywhere, tmp_path):
    path, folder = fmu_everywhere
    wine = _needs("wine")
    scenario = load_scenario(SCENARIO_DIR / "upshift_1_2_short.toml")
    with make_plant(path) as plant:
        recorded = run(scenario, plant=plant, progress=False)
    assert recorded.status == "ok"
    description = read_model_description(str(folder))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    reals = [name for name in INPUTS if not name.startswith("gear_")]
    integers = [name for name in INPUTS if name.startswith("gear_")]
    rows = recorded.inputs[:-1]
    lines = [description.guid, repr(scenario.step_s), str(len(rows)),
             str(len(recorded.start_values)), " ".join(str(refs[n]) for n in recorded.start_values),
             " ".join(repr(v) for v in recorded.start_values.values()),
             str(len(reals)), " ".join(str(refs[n]) for n in reals),
             str(len(integers)), " ".join(str(refs[n]) for n in integers),
             str(len(SIGNALS)), " ".join(str(refs[n]) for n in SIGNALS)]
    columns = [INPUTS.index(n) for n in reals], [INPUTS.index(n) for n in integers]
    lines += [" ".join([repr(float(row[i])) for i in columns[0]] + [str(int(row[i])) for i in columns[1]])
              for row in rows]
    script = tmp_path / "script.txt"
    script.write_text("\n".join(lines) + "\n")

    native = _compile([_needs("gcc"), "-ldl"], tmp_path / "replay")
    linux = subprocess.run([str(native), str(folder / "binaries" / "linux64" / "Driveline.so"), str(script)],
                           capture_output=True, text=True, check=True).stdout
    windows_exe = _compile([sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-windows-gnu"],
                           tmp_path / "replay.exe")
    environment = {**os.environ, "WINEDEBUG": "-all", "WINEPREFIX": str(tmp_path / "wine")}
    shutil.copy(folder / "binaries" / "win64" / "Driveline.dll", tmp_path / "Driveline.dll")
    windows = subprocess.run([wine, str(windows_exe), "Driveline.dll", "script.txt"], cwd=tmp_path,
                             capture_output=True, text=True, check=True, env=environment, timeout=600).stdout
    a = np.array([[float(x) for x in line.split()] for line in linux.splitlines()])
    b = np.array([[float(x) for x in line.split()] for line in windows.splitlines()])
    assert a.shape == b.shape == (len(rows), len(SIGNALS))
    scale = np.maximum(np.ptp(a, axis=0), 1e-12)
    assert np.max(np.abs(a - b) / scale) <= 1e-9
    # and the harness's Linux replay is the closed-loop run itself
    original = np.column_stack([recorded.signal(n)[1:] for n in SIGNALS])
    assert np.max(np.abs(a - original) / scale) <= 1e-9


def test_the_fmi3_fmu_holds_a_library_per_architecture(tmp_path):
    module_or_skip("ziglang", "pip install ziglang==0.17.1")
    path = build_fmu(out_dir=tmp_path, fmi_version=3, platforms=LAYOUTS[3].platforms)
    folder = tmp_path / "extracted"
    with zipfile.ZipFile(path) as archive:
        archive.extractall(folder)
    binaries = folder / "binaries"
    assert sorted(p.name for p in binaries.iterdir()) == sorted(LAYOUTS[3].platforms)

    def elf_exports(library: Path, machine: int) -> set[str]:
        data = library.read_bytes()
        assert data[:4] == b"\x7fELF" and struct.unpack("<H", data[18:20])[0] == machine
        listed = subprocess.run([_needs("nm"), "-D", "--defined-only", str(library)], capture_output=True,
                                text=True, check=True).stdout
        return {line.split()[-1] for line in listed.splitlines() if line.split()[-1].startswith("fmi3")}

    functions = elf_exports(binaries / "x86_64-linux" / "Driveline.so", 62)  # EM_X86_64
    assert len(functions) >= 70 and {"fmi3InstantiateCoSimulation", "fmi3DoStep",
                                     "fmi3GetContinuousStateDerivatives"} <= functions
    assert elf_exports(binaries / "aarch64-linux" / "Driveline.so", 183) == functions  # EM_AARCH64
    dll = (binaries / "x86_64-windows" / "Driveline.dll").read_bytes()
    assert dll[:2] == b"MZ" and b"PE\0\0" in dll[:512] and all(name.encode() in dll for name in functions)
    for folder_name, cputype in (("x86_64-darwin", 0x01000007), ("aarch64-darwin", 0x0100000C)):
        data = (binaries / folder_name / "Driveline.dylib").read_bytes()
        assert struct.unpack("<i", data[4:8])[0] == cputype  # one thin slice per folder in FMI 3.0
        (names,) = _macho_exports(data)
        assert {f"_{name}" for name in functions} <= names
