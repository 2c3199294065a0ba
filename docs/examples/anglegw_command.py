#!/usr/bin/env python3
"""Send one authenticated anglegw command from Python (python-can + python3-cryptography).

The same as `anglegw command --iface vcan0 --key command.key set-zero`: a NOP teaches the
freshness (every CALIB_ACK carries the last accepted value), then the command goes with
freshness + 1 and its MAC, and the CALIB_ACK says what happened. Layout: docs/protocol-design.md,
"Authenticated commands".

    python3 docs/examples/anglegw_command.py --iface vcan0 --key /etc/anglegw/command.key set-zero
    python3 docs/examples/anglegw_command.py --print-frame --key-hex 2b7e...3c --freshness 1 set-zero
"""
import argparse
import os
import sys

from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

COMMANDS = {"nop": 0, "set-zero": 1, "clear-zero": 2, "reset-online": 3, "save": 4}
RESULTS = ["DONE", "REFUSED_DISABLED", "REFUSED_RATE_TOO_HIGH", "REFUSED_NO_VALID_ANGLE",
           "REFUSED_UNKNOWN_COMMAND", "REFUSED_NO_EOL_SET", "FAILED_STORE", "REFUSED_BUSY",
           "REFUSED_E2E", "REFUSED_AUTH", "REFUSED_NO_KEY"]
CMD_ID, ACK_ID = 0x6C0, 0x6C8        # sensor N: + N - 1
CMD_DATA_ID, ACK_DATA_ID = 0x60, 0x70  # sensor N: + N - 1


def crc8h2f(data: bytes) -> int:
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def mac24(key: bytes, data_id: int, command: int, sequence: int, freshness: int) -> bytes:
    """The first 3 bytes of AES-128-CMAC over DataID (2 B) | COMMAND | SEQUENCE | freshness (3 B)."""
    cmac = CMAC(algorithms.AES(key))
    cmac.update(data_id.to_bytes(2, "big") + bytes([command, sequence]) + freshness.to_bytes(3, "big"))
    return cmac.finalize()[:3]


def command_frame(key: bytes, sensor: int, command: int, sequence: int, freshness: int, counter: int) -> bytes:
    data_id = CMD_DATA_ID + sensor - 1
    body = bytearray([counter & 0x0F, command, sequence, 0, 0, 0, 0])
    if command != COMMANDS["nop"]:
        body[3] = freshness & 0xFF
        body[4:7] = mac24(key, data_id, command, sequence, freshness)
    return bytes([crc8h2f(bytes(body) + bytes([data_id]))]) + bytes(body)


def read_key(path: str) -> bytes:
    return bytes.fromhex(open(path, encoding="ascii").read().strip())


def exchange(bus, sensor: int, frame: bytes, timeout_s: float):
    import can
    bus.send(can.Message(arbitration_id=CMD_ID + sensor - 1, data=frame, is_extended_id=False))
    while True:
        answer = bus.recv(timeout_s)
        if answer is None:
            return None
        data = bytes(answer.data)
        if answer.arbitration_id != ACK_ID + sensor - 1 or len(data) != 8:
            continue
        if crc8h2f(data[1:] + bytes([ACK_DATA_ID + sensor - 1])) != data[0] or data[3] != frame[3]:
            continue  # not our answer (another tester's sequence) or corrupt
        return data[4], int.from_bytes(data[5:8], "little")  # RESULT, FRESHNESS


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=COMMANDS)
    parser.add_argument("--iface", default="vcan0")
    parser.add_argument("--sensor", type=int, choices=(1, 2), default=1)
    parser.add_argument("--key", help="key file (32 hex digits)")
    parser.add_argument("--key-hex", help="the key itself (tests)")
    parser.add_argument("--sequence", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=1.0)
    parser.add_argument("--print-frame", action="store_true", help="print the frame (needs --freshness), send nothing")
    parser.add_argument("--freshness", type=int, default=1)
    args = parser.parse_args()
    key = bytes.fromhex(args.key_hex) if args.key_hex else read_key(args.key)
    command = COMMANDS[args.command]
    if args.print_frame:
        print(command_frame(key, args.sensor, command, args.sequence, args.freshness, 0).hex().upper())
        return 0
    import can
    counter = os.getpid() & 0x0F  # not 0 every time: the last tester's counter may be 0 too
    with can.Bus(interface="socketcan", channel=args.iface) as bus:
        learned = None
        for _ in range(3):  # a first frame refused REFUSED_E2E (a repeated counter) brings the gateway in step
            learned = exchange(bus, args.sensor, command_frame(key, args.sensor, 0, args.sequence, 0, counter),
                               args.timeout)
            counter = (counter + 1) & 0x0F
            if learned is None or learned[0] != RESULTS.index("REFUSED_E2E"):
                break
        if learned is None:
            print("no CALIB_ACK within the timeout", file=sys.stderr)
            return 3
        answer = exchange(bus, args.sensor, command_frame(key, args.sensor, command, (args.sequence + 1) & 0xFF,
                                                          learned[1] + 1, counter), args.timeout)
    if answer is None:
        print("no CALIB_ACK within the timeout", file=sys.stderr)
        return 3
    print(RESULTS[answer[0]] if answer[0] < len(RESULTS) else answer[0], "freshness", answer[1])
    return 0 if answer[0] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
