#!/usr/bin/env python3
"""Generate tests/fixtures/xbee.json with Digi's own digi-xbee library (the independent encoder).

    pip install digi-xbee==1.5.0
    python3 tools/gen_xbee_fixtures.py

Each case gives the frame's fields and the exact bytes digi-xbee outputs in API mode 1 and in
escaped API mode 2. `cargo test --test xbee_fixtures` encodes the same fields and compares byte
for byte, and decodes digi's bytes back to the fields. Run once; the JSON is committed.
"""
import json
import digi.xbee
from digi.xbee.models.address import XBee64BitAddress, XBee16BitAddress
from digi.xbee.models.mode import OperatingMode
from digi.xbee.models.status import TransmitStatus, DiscoveryStatus
from digi.xbee.packets.common import TransmitPacket, TransmitStatusPacket, ReceivePacket
from digi.xbee.packets.raw import TX64Packet, TXStatusPacket, RX64Packet

def addr64(v):
    return XBee64BitAddress.from_hex_string("%016X" % v)

def addr16(v):
    return XBee16BitAddress.from_hex_string("%04X" % v)

payloads = [
    b"TxData0A",
    b"$MP1,S,1,G,30.00,5.00,0.00*21\n",
    bytes([0x7E, 0x7D, 0x11, 0x13, 0x00, 0xFF]),
    b"",
    bytes(range(256))[:100],
]
cases = []

def emit(kind, fields, pkt):
    cases.append({
        "kind": kind,
        "fields": fields,
        "api1": pkt.output(escaped=False).hex(),
        "api2": pkt.output(escaped=True).hex(),
    })

for i, data in enumerate(payloads):
    for dest64, dest16 in [(0x0013A200400A0127, 0xFFFE), (0xFFFF, 0xFFFE), (0, 0x1311)]:
        fid = (i * 37 + 1) & 0xFF
        emit("tx", {"frame_id": fid, "dest64": dest64, "dest16": dest16, "radius": i, "options": 0,
                    "data": data.hex()},
             TransmitPacket(fid, addr64(dest64), addr16(dest16), i, 0, rf_data=bytearray(data)))
        emit("tx64", {"frame_id": fid, "dest64": dest64, "options": 0, "data": data.hex()},
             TX64Packet(fid, addr64(dest64), 0, rf_data=bytearray(data)))
        emit("receive", {"src64": dest64, "src16": dest16, "options": 1, "data": data.hex()},
             ReceivePacket(addr64(dest64), addr16(dest16), 1, rf_data=bytearray(data)))
        emit("rx64", {"src64": dest64, "rssi": 0x28 + i, "options": 0, "data": data.hex()},
             RX64Packet(addr64(dest64), 0x28 + i, 0, rf_data=bytearray(data)))

for fid, status in [(1, TransmitStatus.SUCCESS), (0x13, TransmitStatus.NO_ACK), (0x7E, TransmitStatus.CCA_FAILURE)]:
    emit("tx_status", {"frame_id": fid, "status": status.code}, TXStatusPacket(fid, status))
    emit("transmit_status", {"frame_id": fid, "dest16": 0x7D11, "retries": 2, "delivery": status.code,
                             "discovery": 0},
         TransmitStatusPacket(fid, addr16(0x7D11), 2, status, DiscoveryStatus.NO_DISCOVERY_OVERHEAD))

out = {"generator": "tools/gen_xbee_fixtures.py",
       "tool": "digi-xbee " + getattr(digi.xbee, "__version__", "1.5.0"),
       "cases": cases}
with open("tests/fixtures/xbee.json", "w") as f:
    json.dump(out, f, indent=1)
print(len(cases), "cases")
