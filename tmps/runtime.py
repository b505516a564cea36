"""Taichi initialisation (once per process: the command line, a benchmark or a test fixture) and
what the kernels need to know of the backend."""
import resource

import taichi as ti

ARCHS = ("cpu", "cuda", "vulkan")


def init(arch: str = "cpu", fp64: bool = False, **options) -> None:
    if arch not in ARCHS:
        raise ValueError(f"arch = {arch!r}: choose one of {', '.join(ARCHS)}")
    ti.init(arch=getattr(ti, arch), default_fp=ti.f64 if fp64 else ti.f32, log_level=ti.ERROR, **options)


def serialize_light_loops() -> bool:
    """True on CPU backends: launching a parallel loop there costs tens of microseconds, more than a
    serial pass over ~10^4 particles, so loops that do O(1) work per item run serially. On GPUs every
    loop stays parallel."""
    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


def arch_name() -> str:
    return str(ti.lang.impl.current_cfg().arch).split(".")[-1]


def precision() -> str:
    return "f64" if ti.lang.impl.current_cfg().default_fp == ti.f64 else "f32"


def peak_rss_mib() -> float:
    """Peak resident memory of this process so far [MiB] (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
