"""teleop-bag, by its old module name: the command is :mod:`teleop_analysis.bag` (one module
per verb); ``python -m teleop_analysis.bag_cli`` and these names keep working."""
from __future__ import annotations

import sys

from .bag.cli import VERBS, build_parser, main
from .bag.common import PROG
from .bag.export import is_combined_csv, topic_file_stem
from .bag.info import qos_summary

__all__ = ["PROG", "VERBS", "build_parser", "is_combined_csv", "main", "qos_summary",
           "topic_file_stem"]

if __name__ == "__main__":
    sys.exit(main())
