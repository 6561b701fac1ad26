"""A hostile probe of skyshow's live Foxglove stream (docs/SAFETY.md): who
is let in (Foxglove's clients, named origins, the token beyond loopback) and
who is not (foreign pages, DNS-rebound names, slow, greedy, oversized,
wrong-method and silent clients). Prints a JSON summary, one entry a case.

    python3 live_probe.py HOST PORT TOKEN ALLOWED_ORIGIN

HOST:PORT is where the stream listens (a loopback address), TOKEN the one
skyshow printed (or -), ALLOWED_ORIGIN one that --allow-origin named.
Every connection goes to HOST: the probe never leaves this machine.
"""
import asyncio
import json
import socket
import sys
import time

import websockets

PROTOCOL = "foxglove.sdk.v1"


def raw(host, port, request, source="127.0.0.1", timeout=10):
    """Sends `request` as it is; the status line and the body."""
    s = socket.create_connection((host, port), timeout=timeout, source_address=(source, 0))
    s.sendall(request.encode())
    data = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    except OSError:
        pass
    s.close()
    head, _, body = data.decode(errors="replace").partition("\r\n\r\n")
    return head.split("\r\n")[0], body


def upgrade(path, host_header, origin=None, protocol=PROTOCOL, extra=""):
    lines = [f"GET {path} HTTP/1.1", f"Host: {host_header}", "Connection: Upgrade",
             "Upgrade: websocket", "Sec-WebSocket-Version: 13",
             "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ=="]
    if protocol:
        lines.append(f"Sec-WebSocket-Protocol: {protocol}")
    if origin:
        lines.append(f"Origin: {origin}")
    return "\r\n".join(lines) + "\r\n" + extra + "\r\n"


def status_of(line):
    parts = line.split(" ")
    return int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else line


async def foxglove_client(url, origin=None, host_header=None, source="127.0.0.1"):
    """A Foxglove WebSocket client: the negotiated subprotocol and the
    server's first op, or the status it was refused with."""
    host, port = url.split("//")[1].split("/")[0].rsplit(":", 1)
    sock = socket.create_connection((host.strip("[]"), int(port)), timeout=10,
                                    source_address=(source, 0))
    connect_url = url
    if host_header:
        connect_url = url.replace(f"{host}:{port}", host_header)
    try:
        kwargs = {"subprotocols": [PROTOCOL], "max_size": None, "sock": sock, "open_timeout": 10}
        if origin:
            kwargs["origin"] = origin
        async with websockets.connect(connect_url, **kwargs) as ws:
            first = json.loads(await asyncio.wait_for(ws.recv(), timeout=10))
            return {"open": True, "subprotocol": ws.subprotocol, "op": first.get("op")}
    except websockets.exceptions.InvalidStatus as e:
        return {"open": False, "status": e.response.status_code}
    except (OSError, asyncio.TimeoutError, websockets.exceptions.WebSocketException) as e:
        return {"open": False, "error": type(e).__name__}


async def main(host, port, token, allowed):
    out = {}
    q = f"/?token={token}" if token != "-" else "/"
    url = f"ws://{host}:{port}{q}"
    me = f"{host}:{port}"
    # Let in: a tool or Foxglove's desktop app (no Origin), its file://
    # page, a named origin; the same host by another loopback name.
    out["no_origin"] = await foxglove_client(url)
    out["desktop_file_origin"] = await foxglove_client(url, origin="file://")
    out["named_origin"] = await foxglove_client(url, origin=allowed)
    out["localhost_name"] = await foxglove_client(url, host_header=f"localhost:{port}")
    # Kept out: foreign pages, a sandboxed frame, DNS rebinding, no token.
    out["foreign_origin"] = await foxglove_client(url, origin="http://evil.example")
    out["null_origin"] = await foxglove_client(url, origin="null")
    out["rebound_host"] = await foxglove_client(url, host_header=f"evil.example:{port}")
    out["rebound_host_and_origin"] = await foxglove_client(
        url, origin=f"http://evil.example:{port}", host_header=f"evil.example:{port}")
    if token != "-":
        out["no_token"] = await foxglove_client(f"ws://{host}:{port}/")
        out["wrong_token"] = await foxglove_client(f"ws://{host}:{port}/?token={'0' * 32}")
    # Refusals are one line.
    line, body = raw(host, port, upgrade(q, f"evil.example:{port}"))
    out["refusal_text"] = {"status": status_of(line), "lines": len(body.strip().splitlines()),
                           "body": body[:200]}
    # Wrong method, no subprotocol, plain HTTP, oversized, slow.
    out["post"] = status_of(raw(host, port, f"POST {q} HTTP/1.1\r\nHost: {me}\r\nContent-Length: 0\r\n\r\n")[0])
    out["no_subprotocol"] = status_of(raw(host, port, upgrade(q, me, protocol=None))[0])
    out["plain_get"] = status_of(raw(host, port, f"GET {q} HTTP/1.1\r\nHost: {me}\r\nConnection: close\r\n\r\n")[0])
    out["oversized"] = status_of(raw(host, port, upgrade(q, me, extra="X-Big: " + "x" * 20000 + "\r\n"))[0])
    s = socket.create_connection((host, port), timeout=0.1)
    start = time.monotonic()
    answer = b""
    for b in (b"GET / HTTP/1.1\r\nX-Slow: " * 100):
        try:
            s.sendall(bytes([b]))
        except OSError:
            break
        try:
            chunk = s.recv(256)
            if not chunk:
                break
            answer += chunk
        except socket.timeout:
            pass
        if answer or time.monotonic() - start > 20:
            break
        await asyncio.sleep(0.4)
    s.close()
    out["slow"] = {"status": status_of(answer.decode(errors="replace").split("\r\n")[0]),
                   "after_s": round(time.monotonic() - start, 2)}
    # A client that sends 1 MiB is let go; the stream goes on.
    try:
        async with websockets.connect(url, subprotocols=[PROTOCOL], max_size=None,
                                      open_timeout=10) as ws:
            await ws.send(b"\0" * (1 << 20))
            closed = False
            try:
                for _ in range(10000):
                    await asyncio.wait_for(ws.recv(), timeout=5)
            except (websockets.exceptions.ConnectionClosed, asyncio.TimeoutError):
                closed = True
        out["oversized_message_closed"] = closed
    except websockets.exceptions.ConnectionClosed:
        out["oversized_message_closed"] = True
    # Greedy: 4 connections from one address take its share; its fifth is
    # refused at once while another address is let in.
    greedy = [socket.create_connection((host, port), source_address=("127.0.0.1", 0))
              for _ in range(4)]
    await asyncio.sleep(0.3)
    t = time.monotonic()
    out["greedy_fifth"] = await foxglove_client(url)
    out["greedy_fifth"]["after_s"] = round(time.monotonic() - t, 2)
    out["greedy_other_address"] = await foxglove_client(url, source="127.0.0.2")
    for g in greedy:
        g.close()
    # Idle clients: 16 connections from 4 addresses that never send a
    # byte, then 16 finished WebSocket handshakes that never read (nor
    # answer a ping). Each time every place is taken; a new client is told
    # so at once, and gets in once they are let go.
    for case, handshake in (("idle", False), ("silent", True)):
        held = []
        for a in range(3, 7):
            for _ in range(4):
                c = socket.create_connection((host, port), source_address=(f"127.0.0.{a}", 0))
                if handshake:
                    c.sendall(upgrade(q, me).encode())
                held.append(c)
        await asyncio.sleep(0.5)
        start = time.monotonic()
        full = await foxglove_client(url, source="127.0.0.7")
        while True:
            r = await foxglove_client(url, source="127.0.0.7")
            if r.get("open") or time.monotonic() - start > 20:
                break
            await asyncio.sleep(0.2)
        waited = round(time.monotonic() - start, 2)
        out[f"{case}_full"] = full
        out[f"{case}_then"] = {**r, "after_s": waited}
        for c in held:
            c.close()
        await asyncio.sleep(0.5)
    print(json.dumps(out))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]))
