"""The Fast DDS settings of the rcm nodes: service replies wait for a client found just now."""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

SERVICE_PROFILE = Path(__file__).with_name("service_replies.xml")
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"  # Fast DDS 2.x (Jazzy)
PROFILE_IN_WORKING_DIRECTORY = "DEFAULT_FASTRTPS_PROFILES.xml"


def use_service_profile(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Points Fast DDS at service_replies.xml unless another middleware or another Fast DDS XML
    is in use (a user's own profile file wins). Call it before rclpy.init: Fast DDS reads the file
    when the process's first participant is created. True if it did."""
    middleware = environ.get("RMW_IMPLEMENTATION") or "rmw_fastrtps_cpp"
    if not middleware.startswith("rmw_fastrtps") or environ.get(PROFILE_VARIABLE):
        return False
    if Path(PROFILE_IN_WORKING_DIRECTORY).is_file():
        return False
    environ[PROFILE_VARIABLE] = str(SERVICE_PROFILE)
    return True
