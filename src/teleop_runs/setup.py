import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
from setup_common import package_setup  # noqa: E402

package_setup(__file__)
