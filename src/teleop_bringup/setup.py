import glob
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
from setup_common import package_setup  # noqa: E402

# The scenario files have ONE source: <repo>/config/*.yaml, with no copy and no symlink
# under src/; colcon installs them as share/teleop_bringup/config/<name>.yaml (pip: the
# top-level pyproject.toml). colcon asserts on absolute data_files sources, hence paths
# relative to this folder ('../../config/<name>.yaml'); under --symlink-install colcon
# mirrors them into the build base and links through <build-base>/../../config itself.
_HERE = os.path.dirname(os.path.abspath(__file__))
_CONFIG = sorted(os.path.relpath(p, _HERE)
                 for p in glob.glob(os.path.join(_HERE, "..", "..", "config", "*.yaml")))
if not _CONFIG:
    print("teleop_bringup/setup.py: warning: no config/*.yaml, not installing any",
          file=sys.stderr)

package_setup(__file__, extra_data_files=(("share/teleop_bringup/config", _CONFIG),))
