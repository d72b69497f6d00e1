"""The identity of one campaign run and the folder it is stored in.

A run is asked for as ``RunSpec(scenario, controller, seed)`` where ``scenario`` is a
library name or a file. Before anything runs it is *resolved*: the scenario is loaded and
validated once, and the spec carries the validated scenario, its name and its digest
(:func:`scenarios.campaigns.versioning.scenario_digest`). Its key is ``(digest, controller, seed)``:
two specs with the same key are the same run, however the scenario was named, and two
files with the same stem but different contents are different runs. The run is stored in

    <out>/runs/<name>-<digest[:12]>/<controller>/seed_<seed>/

so editing a scenario file gives its runs a new folder instead of serving the old ones.

A run may ask for a *beta variant* of its scenario (``RunSpec(..., beta=0.02)``, what ``drmpc
compare --betas`` plans): the scenario with ``controller.beta`` replaced and the derived name
``<name>-beta<beta>`` (:func:`with_beta`). The risk level is part of the scenario's content,
so each beta has its own digest and folder, and its runs are never mixed with another
beta's; the variants of one scenario form its *family* (:attr:`RunSpec.family`), which the
risk-performance frontier (:mod:`scenarios.reporting.frontier`) puts side by side.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from pydantic import ValidationError

from scenarios.campaigns.versioning import scenario_digest
from scenarios.errors import CampaignError
from scenarios.schema.config import Scenario, format_validation_error, load_scenario

__all__ = ["BETA_SUFFIX", "DIGEST_CHARS", "RunSpec", "beta_variant_name", "dedupe",
           "plan_runs", "resolve", "run_dir", "with_beta"]

log = logging.getLogger(__name__)

DIGEST_CHARS = 12
"""Hex digits of the scenario digest in folder names (48 bits: no collision in practice;
the full digest is stored in ``metrics.json`` and compared)."""

_CONTROLLER_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")

BETA_SUFFIX = "-beta"
"""Separator of a beta variant's name: ``three_zones`` at beta 0.02 is ``three_zones-beta0.02``."""


def beta_variant_name(name: str, beta: float) -> str:
    """Name of the variant of scenario ``name`` at risk level ``beta``.

    The beta is written as Python's shortest round-tripping ``repr`` (``0.02``, ``1e-05``),
    so that two different betas never give the same name.

    Parameters
    ----------
    name : str
        The scenario's name.
    beta : float
        Risk level of the variant, in (0, 1).

    Returns
    -------
    str
        ``f"{name}-beta{beta!r}"``.
    """
    return f"{name}{BETA_SUFFIX}{float(beta)!r}"


def with_beta(scenario: Scenario, beta: float) -> Scenario:
    """Return the variant of ``scenario`` at risk level ``beta`` (validated again).

    ``controller.beta`` is replaced by ``beta`` and the name by :func:`beta_variant_name`;
    everything else (the learner's own ``beta``, the confidence of its ambiguity set,
    included) is unchanged.

    Parameters
    ----------
    scenario : Scenario
    beta : float
        Risk level of the chance constraints, in (0, 1).

    Returns
    -------
    Scenario

    Raises
    ------
    CampaignError
        If ``beta`` is not in (0, 1) or the derived name is not a valid scenario name (too
        long).
    """
    name = beta_variant_name(scenario.name, beta)
    data = scenario.model_dump()
    data["name"] = name
    data["controller"]["beta"] = float(beta)
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise CampaignError(f"--betas {beta!r}: the variant of scenario {scenario.name!r} is "
                            "not a valid scenario: " + format_validation_error(err, name)
                            + " (give the scenario a shorter name)") from None


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign.

    Attributes
    ----------
    scenario : str
        Library name or path of the scenario file, as given.
    controller : str
        Controller name (see :func:`scenarios.loop.controllers.controller_names`).
    seed : int
        Seed of the noise realization.
    digest : str or None
        Digest of the validated scenario (set by :func:`resolve`).
    name : str or None
        The scenario's ``name`` (set by :func:`resolve`).
    config : Scenario or None
        The validated scenario that the run executes (set by :func:`resolve`; not part of
        the spec's equality, which the digest decides).
    beta : float or None
        Risk level of a beta variant (:func:`with_beta`): the run executes ``scenario``
        with ``controller.beta`` replaced by it, under the name ``<name>-beta<beta>``.
        None: the scenario as it is.
    """

    scenario: str
    controller: str
    seed: int
    digest: str | None = None
    name: str | None = None
    config: Scenario | None = field(default=None, compare=False, repr=False)
    beta: float | None = None

    @property
    def scenario_label(self) -> str:
        """The scenario's name (the file stem or library name before resolution)."""
        if self.name is not None:
            return self.name
        return Path(self.scenario).stem if self.scenario.endswith(".toml") else self.scenario

    @property
    def family(self) -> str:
        """Name of the scenario the run is a beta variant of (its own name otherwise)."""
        label = self.scenario_label
        if self.beta is None:
            return label
        return label.removesuffix(beta_variant_name("", self.beta))

    @property
    def key(self) -> tuple[str, str, int]:
        """``(digest, controller, seed)``: the identity of the run."""
        if self.digest is None:
            raise CampaignError(f"run {self.scenario}/{self.controller}/{self.seed} is not "
                                "resolved (call scenarios.campaigns.runspec.resolve)")
        return (self.digest, self.controller, self.seed)

    @property
    def folder(self) -> str:
        """Folder of the scenario's runs, ``<name>-<digest[:12]>``."""
        return f"{self.scenario_label}-{self.key[0][:DIGEST_CHARS]}"

    def describe(self) -> str:
        """Return ``"<name>/<controller>/seed <seed>"`` for messages."""
        return f"{self.scenario_label}/{self.controller}/seed {self.seed}"


def _is_variant(config: Scenario, beta: float) -> bool:
    """Whether ``config`` already is a beta variant at ``beta`` (a spec's own ``config``)."""
    return (config.controller.beta == float(beta)
            and config.name.endswith(beta_variant_name("", beta)))


def resolve(spec: RunSpec, cache: dict[str, Scenario] | None = None) -> RunSpec:
    """Return ``spec`` with its validated scenario, name and digest.

    Parameters
    ----------
    spec : RunSpec
    cache : dict, optional
        ``scenario string -> Scenario``, so that a campaign loads each file once.

    Returns
    -------
    RunSpec

    Raises
    ------
    ScenarioError
        If the scenario cannot be loaded.
    CampaignError
        If the controller name, the seed or the beta is not admissible.
    """
    if spec.beta is not None and (isinstance(spec.beta, bool) or not isinstance(
            spec.beta, int | float) or not (math.isfinite(spec.beta) and 0.0 < spec.beta < 1.0)):
        raise CampaignError(f"beta must be a number in (0, 1), got {spec.beta!r}")
    if not isinstance(spec.seed, int) or isinstance(spec.seed, bool) or spec.seed < 0:
        raise CampaignError(f"seed must be a non-negative integer, got {spec.seed!r}")
    if not _CONTROLLER_NAME.fullmatch(spec.controller):
        raise CampaignError(f"controller name {spec.controller!r}: letters, digits, _ . - "
                            "only")
    if spec.digest is not None:  # already resolved (or read back from a manifest)
        return spec
    config = spec.config
    if config is None:
        if cache is not None and spec.scenario in cache:
            config = cache[spec.scenario]
        else:
            config = load_scenario(spec.scenario)
            if cache is not None:
                cache[spec.scenario] = config
    if spec.beta is not None and not _is_variant(config, spec.beta):
        config = with_beta(config, spec.beta)
    return replace(spec, digest=scenario_digest(config), name=config.name, config=config)


def dedupe(specs: Iterable[RunSpec]) -> list[RunSpec]:
    """Resolve specs and drop repeated keys (first kept), with a warning naming them.

    Raises
    ------
    CampaignError
        If two different scenarios share a name (the tables group runs by name).
    """
    cache: dict[str, Scenario] = {}
    out: dict[tuple[str, str, int], RunSpec] = {}
    repeated: list[RunSpec] = []
    names: dict[str, tuple[str, str]] = {}
    for spec in specs:
        spec = resolve(spec, cache)
        seen = names.setdefault(spec.scenario_label, (spec.key[0], spec.scenario))
        if seen[0] != spec.key[0]:
            raise CampaignError(
                f"scenarios {seen[1]} and {spec.scenario} are both named "
                f"{spec.scenario_label!r} but differ; the tables group runs by scenario "
                "name, so give one of them another `name`")
        if spec.key in out:
            repeated.append(spec)
        else:
            out[spec.key] = spec
    if repeated:
        shown = ", ".join(s.describe() for s in repeated[:5])
        more = f" and {len(repeated) - 5} more" if len(repeated) > 5 else ""
        log.warning("ignored %d repeated run(s), each is run and counted once: %s%s",
                    len(repeated), shown, more)
    return list(out.values())


def _unique(values: Sequence, what: str) -> list:
    seen: dict = {}
    for v in values:
        seen.setdefault(v, None)
    repeated = len(values) - len(seen)
    if repeated:
        dups = sorted({str(v) for v in values if values.count(v) > 1})
        log.warning("%s: ignored %d repeated value(s) (%s); each is run and counted once",
                    what, repeated, ", ".join(dups[:10]))
    return list(seen)


def plan_runs(scenarios: Sequence[str], controllers: Sequence[str], seeds: Sequence[int],
              betas: Sequence[float] | None = None) -> list[RunSpec]:
    """Every (scenario, controller, seed) run of a campaign, resolved, without repeats.

    Repeated seeds, controllers, betas or scenarios (also the same scenario under two names,
    e.g. a library name and its file) are dropped with a warning.

    Parameters
    ----------
    scenarios : sequence of str
        Library names or files.
    controllers : sequence of str
    seeds : sequence of int
    betas : sequence of float, optional
        Risk levels: every (scenario, controller, seed) runs once at each, as the beta
        variant of its scenario (:func:`with_beta`), with the same seeds (paired). None:
        each scenario at its own ``controller.beta``.

    Returns
    -------
    list of RunSpec
        In the order scenario, beta, controller, seed.

    Raises
    ------
    ScenarioError
        If a scenario cannot be loaded.
    CampaignError
        If two different scenarios share a name.
    """
    scenarios = _unique(list(scenarios), "scenarios")
    controllers = _unique(list(controllers), "--controllers")
    seeds = _unique(list(seeds), "--seeds")
    beta_list: list[float | None] = [None] if betas is None else _unique(
        [float(b) for b in betas], "--betas")

    cache: dict[str, Scenario] = {}
    by_digest: dict[str, str] = {}
    kept = []
    for s in scenarios:
        config = cache[s] = load_scenario(s)
        digest = scenario_digest(config)
        if digest in by_digest:
            log.warning("scenario %s is the same as %s (same content); its runs are run "
                        "and counted once", s, by_digest[digest])
            continue
        by_digest[digest] = s
        kept.append(s)
    specs = [resolve(RunSpec(s, c, k, beta=b), cache) for s in kept for b in beta_list
             for c in controllers for k in seeds]
    return dedupe(specs)


def run_dir(out: str | Path, spec: RunSpec) -> Path:
    """Directory of a run: ``<out>/runs/<name>-<digest[:12]>/<controller>/seed_<seed>``.

    An unresolved spec is resolved first (its scenario is loaded).
    """
    if spec.digest is None:
        spec = resolve(spec)
    return Path(out) / "runs" / spec.folder / spec.controller / f"seed_{spec.seed:04d}"
