"""The batch's GPU backend choice (addon/phong_compare/gpu_backend.py) and its retry on OpenGL."""

from __future__ import annotations

import json
from argparse import Namespace
from pathlib import Path

import pytest

from phong_tools.batch import jobs, workers


def _icd(folder: Path, name: str, lib: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(json.dumps({"ICD": {"library_path": lib, "api_version": "1.3"},
                                           "file_format_version": "1.0.0"}))


gb = workers.gpu_backend


def test_cpu_only_drivers_mean_opengl(tmp_path):
    icd = tmp_path / "icd.d"
    _icd(icd, "lvp_icd.json", "/usr/lib/libvulkan_lvp.so")
    assert gb.vulkan_cpu_only({}, [icd], dev=str(tmp_path / "dev")) is True
    # GPU drivers installed beside lavapipe but no GPU device node: still only the CPU device
    _icd(icd, "intel_icd.json", "/usr/lib/libvulkan_intel.so")
    assert gb.vulkan_cpu_only({}, [icd], dev=str(tmp_path / "dev")) is True
    (tmp_path / "dev" / "dri").mkdir(parents=True)
    (tmp_path / "dev" / "dri" / "renderD128").write_text("")
    assert gb.vulkan_cpu_only({}, [icd], dev=str(tmp_path / "dev")) is False
    assert gb.vulkan_cpu_only({}, [tmp_path / "empty"], dev=str(tmp_path / "dev")) is None


def test_listed_drivers_win_over_folders(tmp_path):
    _icd(tmp_path, "gpu.json", "/usr/lib/libvulkan_radeon.so")
    _icd(tmp_path, "cpu.json", "/usr/lib/libvulkan_lvp.so")
    env = {"VK_DRIVER_FILES": str(tmp_path / "cpu.json")}
    assert gb.vulkan_cpu_only(env, [tmp_path], dev=str(tmp_path)) is True
    assert gb.choose("auto", {"VK_ICD_FILENAMES": gb.NO_VULKAN})[0] == "opengl"
    assert gb.choose("vulkan", {})[0] == "vulkan"
    with pytest.raises(ValueError, match="auto, opengl or vulkan"):
        gb.choose("metal")


def test_env_for_hides_and_gives_back_the_driver():
    env = gb.env_for("opengl", {"VK_ICD_FILENAMES": "/x/lvp.json"})
    assert env["VK_ICD_FILENAMES"] == gb.NO_VULKAN and env["VK_DRIVER_FILES"] == gb.NO_VULKAN
    back = gb.env_for("vulkan", env)
    assert back["VK_ICD_FILENAMES"] == "/x/lvp.json" and "VK_DRIVER_FILES" not in back


class _CrashingWorker:
    """A worker that dies of a signal on every attempt, recording the backend of each."""

    def __init__(self):
        self.backend, self.backend_reason, self.seen = "vulkan", "vulkan (asked for)", []

    def run(self, task_path):
        self.seen.append(self.backend)
        return workers.Outcome(False, -11, "Segmentation fault")

    def fall_back_to_opengl(self):
        changed = self.backend != "opengl"
        self.backend = "opengl"
        return changed


def test_a_crash_on_vulkan_is_retried_on_opengl_with_a_note(tmp_path):
    blend = tmp_path / "a.blend"
    blend.write_bytes(b"BLENDER-v304")
    args = Namespace(out=str(tmp_path / "out"), resume=False, retries=2, timeout=60.0, blender=None)
    settings = {"engines": ["eevee"], "shadings": ["phong"], "resolution": None, "scale": None}
    w = _CrashingWorker()
    doc = jobs.SceneJob(blend, "a", args, settings, "code").run(w)
    assert w.seen == ["vulkan", "opengl", "opengl"]
    assert doc["status"] == "error" and "3 attempts" in doc["error"]
    assert any("retried on OpenGL" in n for n in doc["gpu_backend_notes"])


def test_workers_take_the_choice():
    w = workers.PersistentWorker(None, 10.0, backend="opengl")
    assert w.backend == "opengl"
    assert workers.worker_env("opengl")["VK_ICD_FILENAMES"] == gb.NO_VULKAN
    assert w.fall_back_to_opengl() is False
    v = workers.PerFileWorker(None, 10.0, backend="vulkan")
    assert v.fall_back_to_opengl() is True and v.backend == "opengl"
