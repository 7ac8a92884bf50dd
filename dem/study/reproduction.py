"""What ``make reproduce`` computes at a fidelity: the paper's campaign with its seeds, the
accuracy study, the robustness study and the response-surface design, each run once; then the
runs placed by those runs' results (the fitted optima's confirmation runs)."""
from __future__ import annotations

from dem.study import accuracy, campaign, robustness, surface

#: the fidelities with a response-surface study (the campaign presets)
SURFACE_AT = ("quick", "standard")


def runs(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> list:
    """Every run of the reproduction at ``fidelity`` with ``seeds`` that the design fixes, without repeats."""
    out = campaign.paper_campaign(fidelity, seeds) + accuracy.runs(fidelity) + robustness.runs(fidelity, seeds)
    out += surface.runs(fidelity, seeds) if fidelity in SURFACE_AT else []
    return list(dict.fromkeys(out))


def placed_runs(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> list:
    """The runs whose settings the cached ``runs`` decide: the confirmation runs at each cut
    size's fitted optimum and at the paper's optima (``surface.confirmation_runs``), and the
    runs along each ridge path beyond the design (``surface.path_runs``)."""
    if fidelity not in SURFACE_AT:
        return []
    fitted = surface.surfaces(fidelity, seeds)
    return list(dict.fromkeys(surface.confirmation_runs(fitted, fidelity, seeds)
                              + surface.path_runs(fitted, fidelity, seeds)))
