"""Small simulated campaigns of the default biped for tests (importable as ``sim_campaigns``)."""
from __future__ import annotations

from pathlib import Path

#: Variation between simulated repeats used by the small test protocols.
SIM = "sim: {init_qpos_noise: 0.002, friction_range: [0.9, 1.1], mass_scale_range: [0.97, 1.03]}\n"


def simulate_biped(root: Path, protocols: dict[str, str], seed: int):
    """Write ``protocols`` (file name -> YAML text) into ``root``, plan them for the default
    biped's ``default`` controller and simulate; (campaign folder, simulation summary)."""
    from sawbench.campaign import plan_campaign
    from sawbench.sim import runner

    for name, text in protocols.items():
        (root / name).write_text(text)
    camp = plan_campaign([root / n for n in protocols], ["default"], root / "camp", seed=seed, robot="default-biped")
    return camp.path, runner.simulate_campaign(camp.path, progress=False)
