"""``armjog`` for a subprocess whose bus-servo peer is a thread of the test process:
the vendor SDKs wait :data:`machine.PEER_REPLY_TIMEOUT_S` for a status packet, as
:func:`machine.patient_sdks` makes them do in-process (a peer thread on a loaded machine
may answer later than the SDKs' own 34 ms; a real servo answers within 1 ms). Everything
else is the real command line: ``python patient_cli.py calibrate --config FILE``. With
``ARMJOG_TEST_PORTS`` set, pyserial lists made-up USB devices (:mod:`peers.made_up_ports`)."""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from armjog.cli.main import main
from peers import made_up_ports
from peers.machine import PEER_LATENCY_TIMER_MS, SDK_PORT_MODULES

if __name__ == "__main__":
    if os.environ.get(made_up_ports.ENV):
        made_up_ports.install(Path(os.environ[made_up_ports.ENV]))
    for name in SDK_PORT_MODULES:
        importlib.import_module(name).LATENCY_TIMER = PEER_LATENCY_TIMER_MS
    raise SystemExit(main(sys.argv[1:]))
