#!/usr/bin/env python3
"""An independent reading of a stereopsis recording's Foxglove channels (issue 16), outside CI.

    pip install mcap mcap-protobuf-support websockets
    python3 bench/foxglove_check.py run.mcap            # decode the recorded channels
    python3 bench/foxglove_check.py --live 127.0.0.1:8765 [--seconds 30]

The recording is decoded with the protobuf descriptors the file itself carries (mcap-protobuf-
support builds the message classes from each channel's schema), not with our Rust types: it
prints each Foxglove channel's schema and message count, one image's size and encoding, the
mesh's triangle count, the point cloud's size and the camera frames. `--live` connects to a
running `launch run --foxglove` as the Foxglove app would (subprotocol foxglove.sdk.v1),
subscribes to every channel it advertises and counts the messages that arrive.
"""

import argparse
import asyncio
import json
import struct
import sys
from collections import Counter


def check_recording(path):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    counts, schemas, firsts = Counter(), {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "protobuf":
                counts[channel.topic] += 1
                schemas[channel.topic] = schema.name if schema else "-"
                continue
            counts[channel.topic] += 1
            schemas[channel.topic] = schema.name
            if channel.topic not in firsts:
                decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
                firsts[channel.topic] = decoder(message.data)
    print(f"{path}:")
    for topic in sorted(counts):
        print(f"  {topic:22} {schemas[topic]:28} {counts[topic]} messages")
    for side in ("left", "right"):
        image = firsts.get(f"/{side}/image")
        if image is not None:
            print(f"  {side} image: {image.width}x{image.height} {image.encoding}, "
                  f"{len(image.data)} bytes, frame {image.frame_id}")
        regions = firsts.get(f"/{side}/regions")
        if regions is not None:
            n = sum(len(p.points) for p in regions.points)
            print(f"  {side} regions: {len(regions.points)} boundaries, {n} boundary points")
    d = firsts.get("/disparity")
    if d is not None:
        values = struct.unpack(f"<{d.width * d.height}f", d.data)
        known = [v for v in values if v == v]
        print(f"  disparity: {d.width}x{d.height} {d.encoding}, {len(known)} known "
              f"({100 * len(known) / len(values):.1f} %), range {min(known):.2f}..{max(known):.2f} px")
    scene = firsts.get("/scene/mesh")
    if scene is not None:
        for e in scene.entities:
            for t in e.triangles:
                print(f"  mesh entity {e.id!r} in {e.frame_id}: {len(t.points)} vertices, "
                      f"{len(t.indices) // 3} triangles, {len(t.colors)} colours")
    cloud = firsts.get("/scene/points")
    if cloud is not None:
        n = len(cloud.data) // cloud.point_stride
        zs = [struct.unpack_from("<f", cloud.data, i * cloud.point_stride + 8)[0] for i in range(n)]
        print(f"  points: {n} in {cloud.frame_id}, fields {[f.name for f in cloud.fields]}, "
              f"z {min(zs):.3f}..{max(zs):.3f} m")
    tf = firsts.get("/tf")
    if tf is not None:
        for t in tf.transforms:
            v = t.translation
            print(f"  {t.parent_frame_id} -> {t.child_frame_id}: ({v.x:.4f}, {v.y:.4f}, {v.z:.4f}) m")


async def check_live(addr, seconds):
    import websockets

    uri = f"ws://{addr}"
    # The server starts with the run: try for a few seconds.
    for attempt in range(50):
        try:
            ws = await websockets.connect(uri, max_size=None,
                                          subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"])
            break
        except OSError:
            await asyncio.sleep(0.2)
    else:
        sys.exit(f"nothing listens on {uri}")
    async with ws:
        print(f"connected to {uri} ({ws.subprotocol})")
        channels, counts = {}, Counter()
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        next_id = 1
        while loop.time() < end:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=end - loop.time())
            except asyncio.TimeoutError:
                break
            except websockets.ConnectionClosed:
                print("  the server closed: the run ended")
                break
            if isinstance(msg, str):
                op = json.loads(msg)
                if op.get("op") == "serverInfo":
                    print(f"  server {op.get('name')!r}")
                elif op.get("op") == "advertise":
                    subs = []
                    for c in op["channels"]:
                        channels[next_id] = c["topic"]
                        subs.append({"id": next_id, "channelId": c["id"]})
                        next_id += 1
                    print(f"  advertised: {sorted(c['topic'] for c in op['channels'])}")
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif msg and msg[0] == 1:  # message data: opcode, subscription id, time, payload
                sub = struct.unpack_from("<I", msg, 1)[0]
                counts[channels.get(sub, sub)] += 1
        for topic, n in sorted(counts.items()):
            print(f"  {topic}: {n} messages")
        return sum(counts.values())


def main():
    p = argparse.ArgumentParser()
    p.add_argument("recording", nargs="?")
    p.add_argument("--live", metavar="HOST:PORT")
    p.add_argument("--seconds", type=float, default=20)
    a = p.parse_args()
    if a.recording:
        check_recording(a.recording)
    if a.live:
        if asyncio.run(check_live(a.live, a.seconds)) == 0:
            sys.exit("no message arrived")


if __name__ == "__main__":
    main()
