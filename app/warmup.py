"""``python -m app.warmup``: compile the physics kernels into numba's cache.

numba compiles each kernel on its first call and caches the machine code
beside the source (or in ``NUMBA_CACHE_DIR``). Run once after installing
(``make install`` and the Docker image build do), so that no user's first
prediction waits for the compiler. It calls what flights, ensembles, studies
and the inflation planner call: latex, zero-pressure and ballast stacks with
and without the thermal model, a release into two bodies, a measured
(sounding) environment, a lift gas with air in it, Monte Carlo members,
study points, the force balances and the climb to burst. Every compiled
function called from Python is listed with its signatures at the end. Then
it compiles the single-flight kernel ahead of time (:mod:`app.physics.aot`),
which ``stratoplan simulate`` loads without numba, and builds the
land-or-sea index the verdict reads (:mod:`app.export.world`).
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys
import time
from typing import Any


def _workload() -> None:
    import numpy as np

    from app import library
    from app.physics.atmosphere import Environment, WindProfile, standard_atmosphere
    from app.schemas.ensemble import EnsembleSpec
    from app.schemas.study import StudyParameter, StudySpec
    from app.service import ensemble, plans, studies
    from app.service.inflation import plan_inflation, targets_from

    # Latex with burst and parachute; zero-pressure floats with a release into two bodies; ballast through a
    # night: each with the thermal model and without.
    for name in ("weather-balloon-totex-1200", "paper-exp1-dual", "nasa-zpb-ballast-night"):
        for thermal in (True, False):
            library.predict(name, thermal=thermal)
    # A measured profile, as a sounding gives, and a lift gas with air in it.
    z = np.linspace(0.0, 30_000.0, 61)
    air = standard_atmosphere(z)
    u, v = WindProfile.constant(8.0, -3.0).at(z)
    measured = Environment.from_levels(z, air.temperature, air.pressure, u, v)
    plan = library.load_plan("weather-balloon-totex-1200", stack__balloon__purity=0.95)
    for thermal in (True, False):
        plans.run_plan(plan, thermal=thermal, environment=measured)
    # Monte Carlo members (the thermal ones on a shifted sun table) and study points, in this process.
    spec = EnsembleSpec(members=2, seed=0)
    for name, thermal in (("weather-balloon-totex-1200", True), ("paper-exp1-dual", False)):
        ctx = ensemble.context(library.load_plan(name), spec, thermal=thermal)
        ensemble.run_members(ctx, spec, 0, spec.members)
    study = StudySpec(
        parameters=[StudyParameter(path="stack.balloon.gas_mass_kg", values=[1.9, 2.1])],
        metrics=["burst_altitude_m"],
    )
    studies.run_study(library.load_plan("weather-balloon-totex-1200"), study, thermal=False)
    # The inflation planner: force balances to a float altitude, the climb to burst of a latex fill.
    plan_inflation(library.load_plan("paper-exp2-single"), targets_from(float_altitude_m=26_700.0))
    plan_inflation(library.load_plan("weather-balloon-totex-1200"), targets_from(ascent_rate_m_s=5.0))


def compiled_signatures() -> dict[str, list[str]]:
    """Every compiled function of the physics core that has been called from
    Python in this process, with its signatures."""
    from numba.core.registry import CPUDispatcher

    import app.physics

    out: dict[str, list[str]] = {}
    for info in pkgutil.iter_modules(app.physics.__path__):
        module = importlib.import_module(f"app.physics.{info.name}")
        for attr, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.__module__ == module.__name__ and value.signatures:
                out[f"{module.__name__}.{attr}"] = sorted(str(s) for s in value.signatures)
    return out


def _cache_dir(dispatcher: Any) -> str:
    cache = getattr(dispatcher, "_cache", None)
    return str(getattr(cache, "_cache_path", "?"))


def build_ahead_of_time() -> None:
    """Compile the single-flight kernel ahead of time (:mod:`app.physics.aot`), unless
    one that loads is there for these sources. Without a C compiler the CLI keeps
    flying on numba's cache, so a failure is reported, not raised."""
    from app.physics import aot, aot_build

    if aot.load() is not None:
        print(f"stratoplan: the ahead-of-time kernel for these sources is there: {aot.module_path()}", flush=True)
        return
    missing = aot_build.missing_toolchain()
    if missing:
        print(
            f"stratoplan: no ahead-of-time kernel ({missing}); `stratoplan simulate` flies on numba's cache", flush=True
        )
        return
    print(
        "stratoplan: compiling the single-flight kernel ahead of time for `stratoplan simulate` "
        "(half a minute, once per install)...",
        flush=True,
    )
    t0 = time.perf_counter()
    try:
        path = aot_build.build()
        if aot.load() is None:
            raise ImportError(f"{path} was built but does not load")
    except Exception as exc:  # noqa: BLE001 - any compiler failure leaves the numba path, which works
        reason = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        print(
            f"stratoplan: no ahead-of-time kernel ({type(exc).__name__}: {reason}); "
            "`stratoplan simulate` flies on numba's cache instead",
            flush=True,
        )
        return
    print(f"stratoplan: ahead-of-time kernel built in {time.perf_counter() - t0:.0f} s: {path}", flush=True)


def main(ahead_of_time: bool = True) -> int:
    where = os.environ.get("NUMBA_CACHE_DIR") or "beside the sources (__pycache__)"
    print(
        f"stratoplan: compiling the physics kernels into numba's cache, {where} "
        "(once per install; a minute or two on an empty cache)...",
        flush=True,
    )
    t0 = time.perf_counter()
    _workload()
    from app.physics import kernel

    signatures = compiled_signatures()
    n = sum(len(s) for s in signatures.values())
    print(
        f"stratoplan: the kernels are in numba's cache ({n} signatures of {len(signatures)} functions called, "
        f"compiled or loaded in {time.perf_counter() - t0:.0f} s): {_cache_dir(kernel.integrate)}",
        flush=True,
    )
    if ahead_of_time:
        build_ahead_of_time()
    # The land-or-sea check's index (a third of a second to build) is cached the same way.
    from app.export import world

    world.on_land(0.0, 0.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
