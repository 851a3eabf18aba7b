"""teleop-report as a package: plan → runner → metrics/verdicts → tables, figures, document.

* :mod:`.plan` — which runs (case names from the scenario file, controllers from the registry);
* :mod:`.runner` — makes them through the launcher, one bag each;
* :mod:`.metrics`, :mod:`.verdicts`, :mod:`.transparency`, :mod:`.stability` — pure
  functions of the recorded tables and of the linear model (no ROS, no matplotlib);
* :mod:`.tables`, :mod:`.figures`, :mod:`.document` — CSV/Markdown, PNG, REPORT.md;
* :mod:`.cli` — ``teleop-report``.

Importing the package (or one of the pure modules) loads nothing else.
"""


def main(argv: list[str] | None = None) -> int:
    """``teleop-report`` (:func:`.cli.main`)."""
    from .cli import main as cli_main
    return cli_main(argv)
