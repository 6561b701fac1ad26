"""A Foxglove WebSocket client: connects to a skyshow run with the
`foxglove.sdk.v1` subprotocol, subscribes to some channels and counts what
arrives for a while; prints a JSON summary.

    python3 live_client.py ws://127.0.0.1:8765 SECONDS TOPIC [TOPIC ...]
"""
import asyncio
import json
import struct
import sys
import time

import websockets


async def main(url, seconds, topics):
    deadline = time.monotonic() + 60
    while True:  # the run may still be starting
        try:
            ws = await websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)
    out = {"subprotocol": ws.subprotocol, "server": None, "topics": {}, "schemas": {}}
    subs = {}
    async with ws:
        end = None
        while end is None or time.monotonic() < end:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=5)
            except asyncio.TimeoutError:
                break
            if isinstance(msg, str):
                m = json.loads(msg)
                if m.get("op") == "serverInfo":
                    out["server"] = m.get("name")
                elif m.get("op") == "advertise":
                    wanted = []
                    for ch in m["channels"]:
                        out["schemas"][ch["topic"]] = ch.get("schemaName")
                        if ch["topic"] in topics and ch["topic"] not in subs.values():
                            sid = len(subs) + 1
                            subs[sid] = ch["topic"]
                            wanted.append({"id": sid, "channelId": ch["id"]})
                    if wanted:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
                        end = time.monotonic() + seconds
                continue
            if msg[0] != 0x01:  # message data
                continue
            sid, log_time = struct.unpack_from("<IQ", msg, 1)
            payload = msg[13:]
            topic = subs.get(sid)
            if topic is None:
                continue
            t = out["topics"].setdefault(topic, {"count": 0, "log_times": [], "ticks": []})
            t["count"] += 1
            t["log_times"].append(log_time)
            if topic == "/skyshow/ticks":
                t["ticks"].append(json.loads(payload)["tick"])
    for t in out["topics"].values():
        lt = t.pop("log_times")
        t["span_s"] = (lt[-1] - lt[0]) * 1e-9 if len(lt) > 1 else 0.0
    print(json.dumps(out))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], float(sys.argv[2]), sys.argv[3:]))
