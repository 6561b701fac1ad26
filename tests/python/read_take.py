"""Reads a skyshow take with the Python `mcap` reader (an independent
implementation of MCAP) and prints a JSON summary: the profile, the
metadata, the attachments, and per topic its schema, encoding and message
count, with the first message of some channels decoded.

    python3 read_take.py TAKE.mcap            # a closed take (summary, index)
    python3 read_take.py TAKE.mcap --stream   # read front to back, as after a crash

With --stream the file is read record by record until it ends or breaks,
which is how a take whose writer was killed is recovered.
"""
import json
import sys

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap_protobuf.decoder import DecoderFactory


def summarise_stream(path):
    out = {"profile": None, "metadata": {}, "attachments": [], "topics": {},
           "ended": "cleanly"}
    schemas, channels = {}, {}
    decoder = DecoderFactory()
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(record, Header):
                    out["profile"] = record.profile
                elif isinstance(record, Metadata):
                    out["metadata"][record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    out["attachments"].append(record.name)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    s = schemas.get(record.schema_id)
                    # The summary section repeats the channels: keep the counts.
                    out["topics"].setdefault(record.topic, {
                        "schema": s.name if s else "",
                        "encoding": record.message_encoding,
                        "count": 0,
                    })
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    t = out["topics"][ch.topic]
                    t["count"] += 1
                    t["last_log_time"] = record.log_time
                    if "first" not in t:
                        t["first"] = decode(decoder, schemas.get(ch.schema_id), ch, record.data)
        except Exception as e:  # a file cut short by a crash
            out["ended"] = f"{type(e).__name__}: {e}"
    return out


def decode(decoder, schema, channel, data):
    if channel.message_encoding == "json":
        return json.loads(data)
    if channel.message_encoding == "protobuf":
        msg = decoder.decoder_for(channel.message_encoding, schema)(data)
        from google.protobuf.json_format import MessageToDict
        return MessageToDict(msg)
    return None


def summarise_indexed(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        out = {"profile": header.profile, "metadata": {}, "attachments": [], "topics": {},
               "ended": "cleanly"}
        for m in reader.iter_metadata():
            out["metadata"][m.name] = dict(m.metadata)
        for a in reader.iter_attachments():
            out["attachments"].append(a.name)
        for ch in summary.channels.values():
            s = summary.schemas.get(ch.schema_id)
            out["topics"][ch.topic] = {
                "schema": s.name if s else "",
                "encoding": ch.message_encoding,
                "count": summary.statistics.channel_message_counts.get(ch.id, 0),
            }
    return out


if __name__ == "__main__":
    path = sys.argv[1]
    if "--stream" in sys.argv:
        print(json.dumps(summarise_stream(path)))
    else:
        print(json.dumps(summarise_indexed(path)))
