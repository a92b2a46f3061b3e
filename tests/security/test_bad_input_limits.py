"""Files from strangers (issue 16): what a small scene file may make the core allocate, and the
tracebacks that became one ``error:`` line.

Every hostile input is generated here (nothing binary is committed): an .npz of 100M zeros that
compresses to 3.5 MB, 40,000 meshes naming one array, polygon numbers of 1e8 and 1e10, images of
65536^2 and 16000^2 pixels, 10^7 declared triangles, a sparse 1 GB JSON, links to /dev/zero and a
FIFO, JSON nested 10^5 deep, an integer of 5000 digits, names over 255 bytes, duplicate keys, an
arrays path with a folder, and SIGINT / SIGTERM in the middle of a render. Each case checks the
exact message, the exit code and that nothing was written; the memory cases run in a process
whose address space is capped, so "refused before allocation" is what is tested.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from phong_core import builders, cli, limits, save_scene
from phong_core.limits import DEFAULTS, estimate_peak_bytes
from tests.support.helpers import default_sigint

ROOT = Path(__file__).resolve().parents[2]
CAP = 2 << 30  # address space of the capped processes: far below what the refused inputs would take


@pytest.fixture()
def scene(tmp_path):
    """A small valid scene: 3 spheres of 48 triangles, 16 x 12 pixels; (json path, npz path)."""
    path = save_scene(builders.benchmark_scene(8, 4, 16, 12), tmp_path / "in" / "s")
    return path, path.with_suffix(".npz")


def run_cli(*args):
    """cli.main in-process: (exit code, stderr lines)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as e:  # argparse
            code = e.code
    return code, [line for line in err.getvalue().splitlines() if line.strip()]


def run_capped(*args, cap=CAP):
    """``python -m phong_core ARGS`` with its address space capped at ``cap`` bytes."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    p = subprocess.run([sys.executable, "-m", "phong_core", *map(str, args)], capture_output=True, text=True,
                       timeout=300, preexec_fn=limit)
    return p.returncode, [line for line in p.stderr.splitlines() if line.strip()]


def one_error(lines, expected: str):
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert expected in lines[0], f"\n{lines[0]}\nshould contain\n{expected}"


def zeros_member(z: zipfile.ZipFile, key: str, shape, dtype) -> None:
    """An .npy member of zeros written in chunks (deflate makes 800 MB of zeros ~3.5 MB)."""
    dtype = np.dtype(dtype)
    header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": tuple(shape)}
    chunk = bytes(1 << 24)
    with z.open(key + ".npy", "w", force_zip64=True) as f:
        np.lib.format.write_array_header_1_0(f, header)
        left = int(np.prod(shape)) * dtype.itemsize
        while left:
            n = min(left, len(chunk))
            f.write(chunk if n == len(chunk) else chunk[:n])
            left -= n


def write_npz(npz: Path, arrays: dict, zeros: dict = ()) -> None:
    with zipfile.ZipFile(npz, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for k, v in arrays.items():
            b = io.BytesIO()
            np.save(b, v)
            z.writestr(k + ".npy", b.getvalue())
        for k, (shape, dtype) in dict(zeros).items():
            zeros_member(z, k, shape, dtype)


def edit_json(path: Path, change) -> Path:
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))
    return path


# ----------------------------------------------------------------------------- 4. decompressed size
def test_npz_of_100m_zeros_is_refused_from_its_header(scene, tmp_path):
    """Issue 16.4: a few MB of .npz declaring 100M float64 zeros (800 MB) passed 8 GB in
    validate. Refused from the header, before reading: by the vertex bound, and with that
    raised, by the array-bytes bound."""
    path, npz = scene
    arrays = {k: v for k, v in np.load(npz).items() if k != "m0.positions"}
    write_npz(npz, arrays, {"m0.positions": ((33_333_334, 3), np.float64)})
    assert npz.stat().st_size < 8 << 20
    code, lines = run_capped("validate", path)
    assert code == 2
    one_error(lines, "meshes[0].positions: vertices up to this mesh: 33,333,334 is above the limit of 12,000,000 "
                     "(raise it with --max-vertices)")
    code, lines = run_capped("validate", path, "--max-vertices", "1e9", "--max-array-bytes", "100M")
    assert code == 2
    one_error(lines, "meshes[0].positions: array bytes up to this array: 800,000,016 bytes (763 MiB) is above "
                     "the limit of 104,857,600 bytes (100 MiB) (raise it with --max-array-bytes)")


def test_a_shared_array_key_counts_once_per_use(scene, tmp_path):
    """Issue 16.4: 40,000 meshes naming one key passed 8 GB (each mesh is flattened into its
    own copy). Each use counts: the triangle bound stops it at the 134th use, and with the
    counts raised the array-byte bound at the 309th."""
    path, npz = scene
    grid = builders.grid(cells=(100, 150))  # 30,000 triangles, 15,251 vertices
    write_npz(npz, {f"m0.{k}": getattr(grid, k) for k in ("positions", "triangles", "corner_normals",
                                                           "material_index")})
    edit_json(path, lambda d: d.update(meshes=[{"name": f"M{i}", "key": "m0"} for i in range(40_000)]))
    code, lines = run_capped("validate", path)
    assert code == 2
    first = DEFAULTS.triangles // 30_000  # uses that fit: 133
    one_error(lines, f"meshes[{first}].triangles: triangles up to this mesh: {(first + 1) * 30_000:,} is above "
                     f"the limit of 4,000,000 (raise it with --max-triangles)")
    per_use = 8 * (15_251 * 3 + 30_000 * (3 + 9 + 1))
    uses = DEFAULTS.array_bytes // per_use  # whole meshes that fit
    over = uses * per_use + 8 * 15_251 * 3  # the next mesh's positions pass the bound
    assert over > DEFAULTS.array_bytes
    code, lines = run_capped("validate", path, "--max-triangles", "1e12", "--max-vertices", "1e12")
    assert code == 2
    one_error(lines, f"meshes[{uses}].positions: array bytes up to this array: {limits.size_text(over)} is above "
                     f"the limit of 1,073,741,824 bytes (1 GiB) (raise it with --max-array-bytes)")


@pytest.mark.parametrize("value", [10**8, 10**10])
def test_polygon_index_values(scene, tmp_path, value):
    """Issue 16.4: one polygon_index of 1e8 passed validate and took > 8 GB in flat shading
    (1e10: a traceback). Sparse polygon numbers now render in bounded memory (the renderer
    renumbers them); a number beyond Blender's int32 is refused naming the triangle."""
    path, npz = scene
    arrays = dict(np.load(npz))
    poly = np.arange(48, dtype=np.int64)
    poly[5] = value
    arrays["m0.polygon_index"] = poly
    write_npz(npz, arrays)
    out = tmp_path / "out" / "o.png"
    out.parent.mkdir()
    code, lines = run_capped("render", path, "-o", out, "--shading", "flat", "-q")
    if value == 10**8:
        assert code == 0 and lines == [] and out.exists()
    else:
        assert code == 2
        one_error(lines, "meshes[0].polygon_index: triangle 5 has polygon index 10000000000, above 2147483647 "
                         "(Blender's int32 polygon numbers)")
        assert list(out.parent.iterdir()) == []


# ----------------------------------------------------------------------------- 5. image size, triangles
def test_image_size_is_bounded(scene, tmp_path):
    """Issue 16.5: 65536 x 65536 passed the loader, then a MemoryError traceback; --resolution
    16000x16000 passed 8 GB. Pixels times samples per pixel are bounded before the render."""
    path, _ = scene
    out = tmp_path / "o.exr"
    big = path.with_name("big.json")
    doc = json.loads(path.read_text())
    doc["render"].update(resolution_x=65536, resolution_y=65536)
    big.write_text(json.dumps(doc))
    code, lines = run_capped("render", big, "-o", out)
    assert code == 2
    one_error(lines, "render: 65536x65536 pixels: 4,294,967,296 is above the limit of 67,108,864 "
                     "(raise it with --max-samples)")
    code, lines = run_capped("render", path, "-o", out, "--resolution", "16000x16000")
    assert code == 2
    one_error(lines, "16000x16000 pixels: 256,000,000 is above the limit of 67,108,864 (raise it with --max-samples)")
    code, lines = run_cli("render", path, "-o", out, "--resolution", "4000x4000", "--spp", "16")
    assert code == 2
    one_error(lines, "4000x4000 pixels x 16 samples: 256,000,000 is above the limit of 67,108,864 "
                     "(raise it with --max-samples)")
    code, lines = run_cli("render", path, "-o", out, "--resolution", "64x64", "--max-samples", "4095")
    assert code == 2
    one_error(lines, "64x64 pixels: 4,096 is above the limit of 4,095 (raise it with --max-samples)")
    assert not out.exists()


def test_ten_million_triangles_are_refused_from_the_header(scene, tmp_path):
    """Issue 16.5: 10^7 triangles passed 8 GB. The triangle count is bounded from the header."""
    path, npz = scene
    arrays = {k: v for k, v in np.load(npz).items() if k != "m0.triangles"}
    write_npz(npz, arrays, {"m0.triangles": ((10_000_000, 3), np.int64)})
    code, lines = run_capped("validate", path)
    assert code == 2
    one_error(lines, "meshes[0].triangles: triangles up to this mesh: 10,000,000 is above the limit of 4,000,000 "
                     "(raise it with --max-triangles)")


def test_estimated_peak_memory_is_checked_first(scene, tmp_path, monkeypatch):
    """The render's peak memory by estimate, against --max-memory or MemAvailable."""
    path, _ = scene
    out = tmp_path / "o.exr"
    need = estimate_peak_bytes(144, 78, 16, 12, 1)
    code, lines = run_cli("render", path, "-o", out, "--max-memory", "10M")
    assert code == 2
    one_error(lines, f"the render's estimated peak memory: {limits.size_text(need)} is above the limit of "
                     f"10,485,760 bytes (10 MiB) (raise it with --max-memory)")
    monkeypatch.setattr(limits, "available_memory", lambda meminfo="": 1 << 20)
    code, lines = run_cli("render", path, "-o", out)
    assert code == 2
    one_error(lines, f"the render's estimated peak memory {limits.size_text(need)} is above the memory available "
                     f"(1,048,576 bytes (1 MiB), MemAvailable); --max-memory BYTES sets the bound instead")
    assert not out.exists()
    assert run_cli("render", path, "-o", out, "--max-memory", "1G", "-q") == (0, [])


def test_available_memory_reads_meminfo(tmp_path):
    m = tmp_path / "meminfo"
    m.write_text("MemTotal:       24683536 kB\nMemFree:   100 kB\nMemAvailable:   22226904 kB\n")
    assert limits.available_memory(str(m)) == 22226904 * 1024
    assert limits.available_memory(str(tmp_path / "none")) is None


def test_estimate_covers_a_measured_render():
    """The estimate errs high: a 64 x 48 Gouraud render of the 783k-triangle benchmark spheres,
    peak RSS measured in a fresh process, stays below it (and above a third of it)."""
    # VmHWM is this process's own peak: getrusage's ru_maxrss can carry the parent's (a large
    # pytest worker) across the exec that starts the child.
    code = ("import phong_core as pc; from phong_core import builders; pc.retain_freed_memory(); "
            "s = builders.benchmark_scene(512, 256, 64, 48); pc.render(s, shading='gouraud'); "
            "print(next(int(l.split()[1]) * 1024 for l in open('/proc/self/status') if l.startswith('VmHWM')))")
    peak = int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                              check=True).stdout)
    est = estimate_peak_bytes(3 * 512 * 254 * 2 + 3 * 2 * 512, 3 * (512 * 255 + 2), 64, 48)
    assert est / 3 < peak < est, (peak, est)


def test_json_size_and_links_to_endless_files(scene, tmp_path):
    """Issue 16.5: a 1 GB JSON took 2-5 GB; links to an endless device grew without limit.
    The size is checked before reading; only regular files are read (a FIFO does not block)."""
    path, npz = scene
    huge = tmp_path / "huge.json"
    with open(huge, "wb") as f:
        f.truncate(1 << 30)  # sparse: no disk space used
    code, lines = run_capped("validate", huge)
    assert code == 2
    one_error(lines, "huge.json size: 1,073,741,824 bytes (1 GiB) is above the limit of 16,777,216 bytes (16 MiB) "
                     "(raise it with --max-json-bytes)")
    zero = tmp_path / "zero.json"
    zero.symlink_to("/dev/zero")
    code, lines = run_capped("validate", zero)
    assert code == 2
    one_error(lines, f"scene file {str(zero)!r} is not a regular file")
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    code, lines = run_capped("validate", fifo)
    assert code == 2
    one_error(lines, f"scene file {str(fifo)!r} is not a regular file")
    npz.unlink()
    npz.symlink_to("/dev/urandom")
    code, lines = run_capped("validate", path)
    assert code == 2
    one_error(lines, f"arrays: the arrays file {str(npz)!r} is not a regular file")


# ----------------------------------------------------------------------------- 9. one error line
def test_json_nested_deeply(tmp_path, scene):
    """Issue 16.9: JSON nested 10^5 deep raised RecursionError. The depth is measured without
    recursion before parsing."""
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    code, lines = run_cli("validate", deep)
    assert code == 2
    one_error(lines, "deep.json nesting depth: 100,000 is above the limit of 64 (raise it with --max-json-depth)")
    path, _ = scene  # the same inside a free comment of a valid scene; brackets in strings do not count
    edit_json(path, lambda d: d.update({"x-note": "[[[[" * 100, "x-deep": json.loads("[" * 60 + "]" * 60)}))
    assert run_cli("validate", path)[0] == 0
    edit_json(path, lambda d: d.update({"x-deep": json.loads("[" * 69 + "]" * 69)}))  # 70 with the top object
    code, lines = run_cli("validate", path)
    assert code == 2
    one_error(lines, "s.json nesting depth: 70 is above the limit of 64 (raise it with --max-json-depth)")


@pytest.mark.parametrize("where,field,limit", [
    ('"lens": 50.0', "camera.lens", "1e+15"),
    ('"resolution_x": 16', "render.resolution_x", "65536"),
    ('"version": 1', "version", "1e+15"),
])
def test_integer_of_thousands_of_digits(scene, where, field, limit):
    """Issue 16.9: an integer of 4301+ digits raised ValueError without a path (Python's
    int-digit limit). The reader keeps its length and names the field."""
    path, _ = scene
    text = path.read_text()
    key = where.split(":")[0]
    assert where in text
    path.write_text(text.replace(where, f"{key}: {'9' * 5000}", 1))
    code, lines = run_cli("validate", path)
    assert code == 2
    one_error(lines, f"{field}: an integer of 5000 digits is too large (the limit is {limit})")


def test_paths_over_255_bytes(scene, tmp_path):
    """Issue 16.9: a scene or -o path over 255 bytes raised OSError."""
    path, _ = scene
    long_scene = tmp_path / ("s" * 300 + ".json")
    code, lines = run_cli("validate", long_scene)
    assert code == 2
    one_error(lines, f"cannot read scene file {str(long_scene)!r}: File name too long")
    out = tmp_path / "out"
    out.mkdir()
    long_out = out / ("o" * 300 + ".png")
    code, lines = run_cli("render", path, "-o", long_out)
    assert code == cli.EXIT_OUTPUT
    one_error(lines, f"output {str(long_out)!r}: File name too long")
    near = out / ("o" * 240 + ".png")  # fits, but its temporary name beside it would not
    code, lines = run_cli("render", path, "-o", near)
    assert code == cli.EXIT_OUTPUT
    one_error(lines, f"output {str(near)!r}: the file name is longer than this file system allows (255 bytes)")
    assert list(out.iterdir()) == []


def test_duplicate_keys_are_refused(scene):
    """Minor: JSON allows a key twice and json.loads keeps the last; the reader refuses it."""
    path, _ = scene
    text = path.read_text()
    path.write_text(text.replace('"lens": 50.0', '"lens": 50.0, "lens": 35.0', 1))
    code, lines = run_cli("validate", path)
    assert code == 2
    one_error(lines, "camera.lens: given twice (a duplicate key)")
    path.write_text(text.replace('"format": "phong-scene"', '"format": "phong-scene", "format": "phong-scene"', 1))
    code, lines = run_cli("validate", path)
    one_error(lines, "format: given twice (a duplicate key)")


@pytest.mark.parametrize("name", ["sub/s.npz", "./s.npz", "sub\\s.npz", "..", ""])
def test_arrays_name_with_a_folder_is_refused(scene, name):
    """Minor: docs/scene-format.md says no directories; 'sub/x.npz' was accepted."""
    path, npz = scene
    (npz.parent / "sub").mkdir(exist_ok=True)
    shutil.copy(npz, npz.parent / "sub" / "s.npz")
    edit_json(path, lambda d: d.update(arrays=name))
    code, lines = run_cli("validate", path)
    assert code == 2
    one_error(lines, f"arrays: {name!r} must be a file name beside the scene (no directories)")


@pytest.mark.parametrize("sig,code,message", [(signal.SIGTERM, cli.EXIT_TERMINATED, "terminated by SIGTERM"),
                                              (signal.SIGINT, cli.EXIT_INTERRUPTED, "interrupted")])
def test_signal_while_writing_leaves_nothing(tmp_path, sig, code, message):
    """Issue 16.9 and minor: Ctrl-C raised a KeyboardInterrupt traceback, and SIGTERM left the
    hidden temporary image. The signal is sent once the temporary file exists (the image is
    being written): one error line, the exit code, and no file at all."""
    path = save_scene(builders.benchmark_scene(16, 8, 3000, 3000), tmp_path / "in" / "big")
    out = tmp_path / "out"
    out.mkdir()
    for attempt in range(5):
        p = subprocess.Popen([sys.executable, "-m", "phong_core", "render", str(path), "-o", str(out / "o.exr"), "-q"],
                             stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
        t0 = time.time()
        while p.poll() is None and not any(q.name.startswith(".") for q in out.iterdir()) and time.time() - t0 < 120:
            time.sleep(0.001)
        p.send_signal(sig)
        stderr = p.communicate(timeout=120)[1]
        lines = [line for line in stderr.splitlines() if line.strip()]
        if (out / "o.exr").exists():  # the write finished before the signal arrived: try again
            assert p.returncode == 0 or (len(lines) == 1 and lines[0].startswith(f"error: {message} ("))
            assert [q.name for q in out.iterdir()] == ["o.exr"]
            (out / "o.exr").unlink()
            continue
        assert p.returncode == code, stderr
        one_error(lines, f"error: {message} (nothing written)")
        assert list(out.iterdir()) == []
        return
    pytest.fail("the image was written whole before the signal arrived, five times")


def test_npz_with_a_huge_directory_is_refused_before_reading_it(scene):
    """The zip directory is read whole when the .npz is opened: its declared member count is
    bounded first (a mesh has 6 array fields: positions, triangles, corner normals, material and
    polygon indices, UVs; 3 meshes, 1024 more members are allowed)."""
    path, npz = scene
    arrays = dict(np.load(npz))
    with zipfile.ZipFile(npz, "a") as z:
        for i in range(2000):
            z.writestr(f"pad{i}.npy", b"")
    code, lines = run_cli("validate", path)
    assert code == 2
    one_error(lines, f"arrays: s.npz declares {len(arrays) + 2000} members; the scene's meshes use at most 18 "
                     f"(1024 more are allowed)")


@pytest.mark.parametrize("umask,mode", [(0o022, 0o644), (0o027, 0o640)])
def test_images_take_the_umask_permissions(scene, tmp_path, umask, mode):
    """Minor: output files were 0600 whatever the umask (the temporary file's mode)."""
    path, _ = scene
    out = tmp_path / "o.png"
    subprocess.run([sys.executable, "-m", "phong_core", "render", str(path), "-o", str(out), "-q"], check=True,
                   timeout=120, preexec_fn=lambda: os.umask(umask))
    assert out.stat().st_mode & 0o777 == mode
