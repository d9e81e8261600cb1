"""Test campaigns: a plan of runs, each recorded in one folder, indexed and reported.

A plan (``plan``: TOML, validated like the rig file) lists runs, each a damper configuration, an
inclination θD and a spin (one speed, a list of held speeds, or a profile file). ``configure``
turns the rig file into each run's own (the model's dampers and the simulated card's truth
follow the run, the damper cells are moved to the dampers the run fits) and refuses, before the
first run, what the rig file cannot do. ``folder`` is the campaign's state: the set of complete
recordings in its folder, so a crash resumes by looking, not by remembering. ``runner`` builds
each run's session; ``catalog`` is the SQLite index of the folder's recordings (rebuilt from them
at will); ``report`` writes ``report.md`` with its figures.

It may import ``sim``, ``daq``, ``recordings`` and the rest of ``rig`` below the CLI: never
``rig.cli``, ``rig.cli.commands`` or ``gui`` (pyproject's import-linter contracts). The window's
campaign view (``gui/campaign_view.py``) and the CLI (``hwm campaign``, ``hwm catalog``) are
views over it.
"""

from rig.campaign.plan import CampaignPlan, PlanError, PlannedRun, load_plan, parse_plan

__all__ = ["CampaignPlan", "PlanError", "PlannedRun", "load_plan", "parse_plan"]
