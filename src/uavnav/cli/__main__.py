"""``python -m uavnav.cli``: the same entry point as the ``uavnav`` command."""

from uavnav.cli import main

main()
