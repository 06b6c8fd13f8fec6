"""A segmenter's search space: the settings a tuning experiment tries, declared beside its defaults.

Each ``conf/segmenter/<name>.yaml`` may hold a ``search`` mapping, which is the harness's, not a
parameter of the segmenter (:func:`without_search` takes it out before the class is built, the
stage cache keyed, or the record written)::

    search:
      source: "TCPDBench (van den Burg & Williams 2020): a penalty grid numpy.logspace(-3, 3, 101)"
      grid:
        pen: {logspace: [-3, 3, 7]}     # numpy.logspace(start, stop, num): 10**-3 .. 10**3
        model: [l2, rbf]                # a list of values

A value of ``grid`` is a non-empty list of values or one range spec: ``{logspace: [start, stop,
num]}`` (``numpy.logspace``, base 10, as TCPDBench's ``cpt_manual_penalty``) or ``{linspace:
[start, stop, num]}`` or ``{range: [start, stop, step]}`` (integers, ``stop`` excluded, as
Python's ``range``). Every key is overridable like any other, e.g.
``'segmenter.search.grid.pen=[1,10]'``.

The settings (:func:`grid_settings`) are the defaults first (id ``default``, no change), then
the grid's product in the order the keys and values are written, without the points equal to
the defaults. When there are more than a bound, :func:`select_settings` keeps the defaults and a
random subset of the rest drawn with a stated seed, in grid order. A setting's id
(:func:`setting_id`) is its changes as ``key=value`` joined by ``,``: the same setting has the
same id in every run.
"""

from __future__ import annotations

import copy
import itertools
import json
import math

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

#: The key of the search space in a segmenter's config.
SEARCH_KEY = "search"
#: The keys of the search space itself.
SPACE_KEYS = ("source", "grid")
#: The range specs a grid value may be, and what numpy or Python function expands each.
RANGE_SPECS = {"logspace": "numpy.logspace(start, stop, num), base 10",
               "linspace": "numpy.linspace(start, stop, num)",
               "range": "range(start, stop, step), integers"}
#: The id of the defaults.
DEFAULT_ID = "default"


def without_search(segmenter_cfg):
    """``segmenter_cfg`` (a DictConfig or a dict) without its ``search`` mapping; the object
    itself when it has none (``segmenter_cfg`` is never changed). What builds the segmenter,
    keys its fits and fills its record."""
    if SEARCH_KEY not in segmenter_cfg:
        return segmenter_cfg
    if isinstance(segmenter_cfg, DictConfig):  # a copy under the same parent: ${seed} still resolves
        out = copy.copy(segmenter_cfg)
        with open_dict(out):
            del out[SEARCH_KEY]
        return out
    return {k: v for k, v in segmenter_cfg.items() if k != SEARCH_KEY}


def expand_values(key: str, spec) -> list:
    """The values of one grid entry: ``spec`` itself when it is a list, else the range spec's
    values. Raises ValueError for an empty list or a malformed spec; its message starts with the
    key at fault (``key`` or ``key.<spec>``) and ``": "``."""
    if OmegaConf.is_config(spec):
        spec = OmegaConf.to_container(spec, resolve=True)
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ValueError(f"{key}: an empty list; give at least one value (the defaults are always tried)")
        return list(spec)
    forms = "; ".join(f"{{{name}: [...]}}: {what}" for name, what in RANGE_SPECS.items())
    if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in RANGE_SPECS):
        raise ValueError(f"{key}: got {spec!r}; give a list of values or one range spec ({forms})")
    (name, args), = spec.items()
    if OmegaConf.is_config(args):
        args = OmegaConf.to_container(args, resolve=True)
    if not (isinstance(args, (list, tuple)) and len(args) == 3
            and all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a) for a in args)):
        raise ValueError(f"{key}.{name}: got {args!r}; give three numbers ({RANGE_SPECS[name]})")
    if name == "range":
        if not all(float(a).is_integer() for a in args) or args[2] == 0:
            raise ValueError(f"{key}.range: got {args!r}; give three integers start, stop, step (step not 0)")
        values = list(range(int(args[0]), int(args[1]), int(args[2])))
    else:
        if not float(args[2]).is_integer() or args[2] < 1:
            raise ValueError(f"{key}.{name}: got num={args[2]!r}; the number of values must be an integer >= 1")
        fn = np.logspace if name == "logspace" else np.linspace
        values = [float(f"{v:.12g}") for v in fn(args[0], args[1], int(args[2]))]  # 1e-3, not 0.0010000000000000002
    if not values:
        raise ValueError(f"{key}.range: {args!r} gives no value; stop must lie beyond start in the step's direction")
    return values


def space_grid(search) -> dict[str, list]:
    """Parameter -> its values, in the order written, of a ``search`` mapping (None: empty)."""
    if search is None:
        return {}
    if OmegaConf.is_config(search):
        search = OmegaConf.to_container(search, resolve=True)
    grid = search.get("grid") or {}
    return {str(k): expand_values(f"grid.{k}", v) for k, v in grid.items()}


def setting_id(changes: dict) -> str:
    """The id of a setting: its changes from the defaults as ``key=value``, joined by ``,`` in
    the grid's key order (``default`` for none). Values are written as JSON (``pen=0.001``,
    ``model=l2``, ``n_dims=[2,3]``, ``gamma=null``)."""
    if not changes:
        return DEFAULT_ID
    return ",".join(f"{k}={v if isinstance(v, str) else json.dumps(v, separators=(',', ':'))}"
                    for k, v in changes.items())


def grid_settings(grid: dict[str, list], defaults: dict) -> list[dict]:
    """Every setting of ``grid`` as its changes from ``defaults``: ``{}`` (the defaults) first,
    then the product of the grid in order, each point once, without those equal to the defaults
    (a parameter at its default value is no change)."""
    out, seen = [{}], {DEFAULT_ID}
    keys = list(grid)
    for values in itertools.product(*(grid[k] for k in keys)):
        changes = {k: v for k, v in zip(keys, values) if v != defaults.get(k)}
        sid = setting_id(changes)
        if sid not in seen:
            seen.add(sid)
            out.append(changes)
    return out


def select_settings(settings: list[dict], max_settings: int | None, seed: int) -> list[dict]:
    """``settings`` when there are at most ``max_settings`` (None: no bound); else the first (the
    defaults) and ``max_settings - 1`` of the others drawn without replacement by
    ``numpy.random.default_rng(seed)``, kept in grid order."""
    if max_settings is None or len(settings) <= max_settings:
        return list(settings)
    if max_settings < 1:
        raise ValueError(f"max_settings must be >= 1 (the defaults), got {max_settings}")
    rng = np.random.default_rng(seed)
    picked = np.sort(rng.choice(np.arange(1, len(settings)), size=max_settings - 1, replace=False))
    return [settings[0], *(settings[i] for i in picked)]


def tuning_settings(cfg) -> list[tuple[int, str, dict]]:
    """The settings one job of ``experiment=tuning`` evaluates, as ``(order, id, changes)``:
    the grid of ``segmenter.search`` (:func:`grid_settings`, against the segmenter's configured
    values), bounded by ``experiment.tuning.max_settings`` with ``experiment.tuning.seed``
    (:func:`select_settings`). ``order`` is the setting's place in the whole grid (0: the
    defaults), so the same setting has the same order whichever subset a bound keeps. A config
    without ``experiment.tuning`` has one setting, its own: ``[(0, "default", {})]``."""
    tuning = cfg.experiment.get("tuning") if "experiment" in cfg else None
    if tuning is None:
        return [(0, DEFAULT_ID, {})]
    defaults = OmegaConf.to_container(without_search(cfg.segmenter), resolve=True)
    every = grid_settings(space_grid(cfg.segmenter.get(SEARCH_KEY)), defaults)
    order = {setting_id(s): i for i, s in enumerate(every)}
    kept = select_settings(every, tuning.get("max_settings"), int(tuning.get("seed") or 0))
    return [(order[setting_id(s)], setting_id(s), s) for s in kept]


def with_setting(cfg, changes: dict):
    """A copy of ``cfg`` whose segmenter has ``changes`` (parameter -> value) applied."""
    out = copy.deepcopy(cfg)
    with open_dict(out):
        for key, value in changes.items():
            OmegaConf.update(out, f"segmenter.{key}", value, merge=False)
    return out
