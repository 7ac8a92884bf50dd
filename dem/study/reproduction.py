"""What ``make reproduce`` computes at a fidelity: the paper's campaign with its seeds, the
accuracy study and the robustness study, each run once."""
from __future__ import annotations

from dem.study import accuracy, campaign, robustness


def runs(fidelity: str, seeds=campaign.DEFAULT_SEEDS) -> list:
    """Every run of the reproduction at ``fidelity`` with ``seeds``, without repeats."""
    return list(dict.fromkeys(campaign.paper_campaign(fidelity, seeds) + accuracy.runs(fidelity)
                              + robustness.runs(fidelity, seeds)))
