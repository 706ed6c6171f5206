"""Which environment class the pipeline builds: the bundle's, or a subclass named by an entry point.

Training (``TrainConfig.env_class``) and sweeps (``env_class=``) take an entry point,
``"package.module:Class"``, or the class itself, so that a subclass of
:class:`~invland_lib.envs.landing_env.InvertedLandingEnv` with another reward or another sensor
(:meth:`~invland_lib.envs.landing_env.InvertedLandingEnv._reward`, ``_observe``) reaches training, sweeps
and their provenance without a copy of the pipeline. A string survives config.json and pickling to
worker processes unchanged; a class must be importable by its module and name to go to a worker.
"""

from __future__ import annotations

import importlib

from invland_lib.envs.landing_env import InvertedLandingEnv

ENV_ENTRY_POINT = "invland_lib.envs.landing_env:InvertedLandingEnv"


def entry_point(cls: type) -> str:
    """``"module:Class"`` of ``cls`` (what :func:`env_class` resolves back to it)."""
    return f"{cls.__module__}:{cls.__qualname__}"


def env_class(spec: str | type | None = None) -> type[InvertedLandingEnv]:
    """The environment class ``spec`` names: None for the bundle's own, ``"module:Class"`` or the class.

    Anything but :class:`InvertedLandingEnv` or a subclass of it is a ValueError naming ``spec``: the
    pipeline reads the env's simulator, options record and outcome ``info``, which a subclass keeps.
    """
    if spec is None:
        return InvertedLandingEnv
    if isinstance(spec, str):
        module, _, name = spec.partition(":")
        if not module or not name:
            raise ValueError(f"env_class must be an entry point 'package.module:Class', got {spec!r}")
        try:
            obj = importlib.import_module(module)
            for part in name.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as err:
            raise ValueError(f"env_class {spec!r} cannot be imported: {err}") from None
    else:
        obj = spec
    if not (isinstance(obj, type) and issubclass(obj, InvertedLandingEnv)):
        raise ValueError(f"env_class {spec!r} is not InvertedLandingEnv or a subclass of it")
    return obj
