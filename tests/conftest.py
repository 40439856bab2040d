import os
import sys

# Tests run on one XLA host device unless the caller chose otherwise (pytest-xdist already
# spreads tests over the cores); the multi-device path has its own test in a subprocess.
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
sys.path.insert(0, os.path.dirname(__file__))
