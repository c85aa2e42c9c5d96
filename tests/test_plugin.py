"""LeRobot's own plugin discovery finds this distribution, with no extra flag."""

import importlib.metadata
import subprocess
import sys


def test_distribution_name_matches_lerobots_plugin_prefix():
    names = {d.metadata.get("Name") for d in importlib.metadata.distributions()}
    assert "lerobot_policy_ats" in names


def test_register_third_party_plugins_imports_lerobot_ats():
    # a fresh interpreter, so that nothing of lerobot_ats is imported before discovery runs
    code = (
        "import sys\n"
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "assert 'lerobot_ats' not in sys.modules\n"
        "register_third_party_plugins()\n"
        "assert 'lerobot_policy_ats' in sys.modules and 'lerobot_ats' in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
