"""The Colosseum perturbation factors, their names, and how a ``perturbation=`` argument is parsed."""
from __future__ import annotations

from typing import Sequence

# The 14 Colosseum factors (arXiv 2402.08191 v2), in the order of its collection-strategy table.
FACTORS: tuple[str, ...] = (
    "mo_color", "ro_color", "mo_texture", "ro_texture", "mo_size", "ro_size", "light_color", "table_color",
    "table_texture", "distractor", "background_texture", "camera_pose", "object_friction", "object_mass",
)
ALL = "all"
NONE = "none"
SETTINGS: tuple[str, ...] = (NONE, *FACTORS, ALL)
"""Every value a ``perturbation=`` name may take: the baseline, the 14 factors, and all of them at once."""

PHYSICAL_FACTORS: frozenset[str] = frozenset({"object_friction", "object_mass"})
GEOMETRY_FACTORS: frozenset[str] = frozenset({"mo_size", "ro_size", "distractor"})
"""Factors that change what is built, so the scene is rebuilt (reconfigured) at every reset."""
VISUAL_FACTORS: frozenset[str] = frozenset(FACTORS) - PHYSICAL_FACTORS - GEOMETRY_FACTORS
"""Factors that change only what the cameras see (they do nothing in an env without a renderer)."""


class FactorNotApplicable(ValueError):
    """A factor was asked for on a task it does not apply to (reported, never silently run as the baseline)."""


def parse_factor_names(perturbation: str | Sequence[str] | None) -> tuple[str, ...]:
    """Validate a ``perturbation=`` value: one name or a list of names from :data:`SETTINGS`.

    Returns the requested names in :data:`SETTINGS` order without duplicates; ``None`` and ``"none"`` give ().
    ``"all"`` is kept as is (its expansion depends on the task, see :func:`resolve_factors`).
    """
    if perturbation is None:
        return ()
    names = [perturbation] if isinstance(perturbation, str) else list(perturbation)
    unknown = [n for n in names if not isinstance(n, str) or n not in SETTINGS]
    if unknown:
        raise ValueError(f"unknown perturbation factor(s) {unknown}; valid: {', '.join(SETTINGS)}")
    if NONE in names and len(set(names)) > 1:
        raise ValueError(f"perturbation 'none' cannot be combined with other factors, got {names}")
    return tuple(n for n in SETTINGS if n in names and n != NONE)


def resolve_factors(perturbation: str | Sequence[str] | None, task: str, applicable: Sequence[str],
                    reasons: dict[str, str]) -> tuple[str, ...]:
    """The factors to run on ``task``: ``all`` expands to every applicable factor; asking for a factor that
    does not apply raises :class:`FactorNotApplicable` with the reason from ``reasons``."""
    names = parse_factor_names(perturbation)
    if ALL in names:
        return tuple(applicable)
    missing = [n for n in names if n not in applicable]
    if missing:
        why = "; ".join(f"{n}: {reasons.get(n, 'not configured')}" for n in missing)
        raise FactorNotApplicable(
            f"perturbation factor(s) {missing} do not apply to {task} ({why}); applicable: {', '.join(applicable)}"
        )
    return names
