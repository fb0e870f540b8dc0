"""CAN tools of the assg ECU (docs/tools.md; the protocol is firmware/can/assg.dbc, docs/can.md).

Modules:
  - ecu      :class:`Ecu`, the master's API (commands, parameters, status, keep-alive)
  - e2e      AUTOSAR E2E Profile 1 (CRC-8 0x1D, alive counter 0..14)
  - dbc      loading the DBC, node-id translation (id = dbc_id - 1 + node)
  - busopt   python-can bus options (-i/-c/-b, CAN_INTERFACE/CAN_CHANNEL, ~/.canrc)
  - busload  frame lengths with worst-case stuffing, DBC and observed bus load
  - decode   decoding frames of any node, the decoded-signal CSV
  - nodecheck  two ECUs answering as one node, told from their Status Ticks
  - ctl, log, monitor, plot   the assg-ctl, assg-log, assg-monitor, assg-plot CLIs
  - candoc   writes docs/can.md from the DBC
"""

from .dbc import DbcError, IdMap, load_db
from .ecu import (Ecu, EcuConflict, EcuError, EcuFault, EcuRejected, EcuTimeout, ParamError, ParamValue, Sample,
                  Status, Telemetry, ValueRefused)

__all__ = ["DbcError", "Ecu", "EcuConflict", "EcuError", "EcuFault", "EcuRejected", "EcuTimeout", "IdMap", "ParamError",
           "ParamValue", "Sample", "Status", "Telemetry", "ValueRefused", "load_db"]
