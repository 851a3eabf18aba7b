"""Run a module as ``python -m`` would, then write this process's peak RSS (KiB) to a file.

``python bench/_peak.py OUT.txt MODULE [ARGS ...]``: the exit status is the module's; OUT.txt
holds ``ru_maxrss`` of this process (the module's whole life, whatever it imported)."""
from __future__ import annotations

import resource
import runpy
import sys


def main() -> int:
    out, module, *args = sys.argv[1:]
    sys.argv = [module, *args]
    status = 0
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        with open(out, "w") as fh:
            fh.write(f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}\n")
    return status


if __name__ == "__main__":
    sys.exit(main())
