#!/usr/bin/python3
"""Reads a run's TensorBoard event files with the standard library alone, as a second reader
beside bcpo's own (which shares the writer's protobuf messages): a CRC-32C of its own, the TFRecord
framing and the protobuf wire format decoded by hand at TensorBoard's field numbers (Event:
wall_time 1, step 2, file_version 3, summary 5; Summary: value 1; Value: tag 1, simple_value 2).

Checks: both CRCs of every record, the first record is the file-version event, steps of each tag
strictly increase, and every scalar equals the run's metrics.csv cell at its step under the tag
bcpo documents (docs/plots.md). Usage: check_event_files.py RUN_DIR. Exits 1 naming the first
problem."""
import csv
import math
import struct
import sys
from pathlib import Path


def crc32c_table():
    table = []
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1  # Castagnoli, reflected
        table.append(c)
    return table


TABLE = crc32c_table()


def crc32c(data):
    c = 0xFFFFFFFF
    for b in data:
        c = TABLE[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def masked(data):
    c = crc32c(data)
    return (((c >> 15) | (c << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def varint(buf, at):
    value = shift = 0
    while True:
        b = buf[at]
        at += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return value, at


def fields(buf):
    """(field number, wire type, value) of a message: ints for varints, bytes otherwise."""
    at = 0
    while at < len(buf):
        key, at = varint(buf, at)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, at = varint(buf, at)
        elif wire == 1:
            value, at = buf[at:at + 8], at + 8
        elif wire == 2:
            length, at = varint(buf, at)
            value, at = buf[at:at + length], at + length
        elif wire == 5:
            value, at = buf[at:at + 4], at + 4
        else:
            raise ValueError(f"wire type {wire}")
        yield number, wire, value


def records(path):
    data = path.read_bytes()
    at = 0
    while at < len(data):
        header = data[at:at + 8]
        if len(header) < 8 or len(data) - at < 12:
            raise ValueError(f"{path}: a record cut short at byte {at}")
        if struct.unpack("<I", data[at + 8:at + 12])[0] != masked(header):
            raise ValueError(f"{path}: the length's CRC does not match at byte {at}")
        length = struct.unpack("<Q", header)[0]
        body = data[at + 12:at + 12 + length]
        crc = data[at + 12 + length:at + 16 + length]
        if len(body) < length or len(crc) < 4:
            raise ValueError(f"{path}: a record cut short at byte {at}")
        if struct.unpack("<I", crc)[0] != masked(body):
            raise ValueError(f"{path}: the data's CRC does not match at byte {at}")
        yield body
        at += 16 + length


def events(path):
    for body in records(path):
        event = {"step": 0, "values": []}
        for number, _, value in fields(body):
            if number == 1:
                event["wall_time"] = struct.unpack("<d", value)[0]
            elif number == 2:
                event["step"] = value
            elif number == 3:
                event["file_version"] = value.decode()
            elif number == 5:
                for n, _, v in fields(value):
                    if n != 1:
                        continue
                    tag, scalar = None, None
                    for vn, _, vv in fields(v):
                        if vn == 1:
                            tag = vv.decode()
                        elif vn == 2:
                            scalar = struct.unpack("<f", vv)[0]
                    event["values"].append((tag, scalar))
        yield event


AGENT = {"critic_loss", "actor_loss", "alpha", "entropy", "q"}


def tag_of(column):
    if column in AGENT:
        return "agent/" + column
    if column in ("episode", "return", "length"):
        return "train/" + column
    if column.startswith("context_"):
        return "context/" + column[len("context_"):]
    if column == "steps_per_second":
        return "perf/steps_per_second"
    if column == "updates":
        return "agent/updates"
    if column in ("beta", "window"):
        return "bcpo/" + column
    if column.startswith("encoder_"):
        return "encoder_update/" + column[len("encoder_"):]
    return "encoder/" + column


def main(run_dir):
    run = Path(run_dir)
    files = sorted((run / "tb").glob("events.out.tfevents.*"))
    if not files:
        return f"{run}/tb: no event file"
    logged = {}
    last_step = {}
    for i, path in enumerate(files):
        for j, event in enumerate(events(path)):
            if i == 0 and j == 0 and not event.get("file_version", "").startswith("brain.Event:"):
                return f"{path}: the first record is not the file-version event"
            for tag, scalar in event["values"]:
                if scalar is None or tag.startswith("_hparams_/"):
                    continue
                if tag in last_step and event["step"] <= last_step[tag]:
                    return f"{path}: {tag} at step {event['step']} after step {last_step[tag]}"
                last_step[tag] = event["step"]
                logged[(tag, event["step"])] = scalar
    with open(run / "metrics.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, expected = rows[0], 0
    for row in rows[1:]:
        step = int(row[0])
        for column, cell in zip(header[1:], row[1:]):
            if cell == "" or not math.isfinite(float(cell)):
                continue
            key = (tag_of(column), step)
            want = struct.unpack("<f", struct.pack("<f", float(cell)))[0]
            if key not in logged:
                return f"{key[0]} at step {step}: in metrics.csv, not in the log"
            if logged[key] != want:
                return f"{key[0]} at step {step}: log {logged[key]}, metrics.csv {cell}"
            expected += 1
    if expected == 0:
        return f"{run}/metrics.csv: no cell to compare"
    print(f"check_event_files: {len(files)} file(s), {expected} metrics.csv cells equal in the log")
    return None


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    try:
        problem = main(sys.argv[1])
    except ValueError as e:
        problem = str(e)
    if problem:
        print("check_event_files:", problem, file=sys.stderr)
        sys.exit(1)
