#!/usr/bin/env python3
"""Issue 17's soak (outside CI): a 300-frame stereo movie under `launch up`, a kill -9 of a
random stage (seeded) every 20 frames. Reports every frame built or not, each stage's resident
memory (sampled every 0.2 s) over the first and the last 50 frames, and what is left under
iceoryx2's directories and /dev/shm afterwards.

    cargo build --release --workspace && python3 bench/soak.py [FRAMES] [SEED]

Frames are 400x340 windows sliding across Middlebury's Cones and Teddy (data/), at block 4.
Needs numpy and pillow."""
import os, random, re, signal, subprocess, sys, tempfile, time
from PIL import Image

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
frames = int(sys.argv[1]) if len(sys.argv) > 1 else 300
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
work = tempfile.mkdtemp(prefix="stereopsis-soak-")
pairs = [
    [Image.open(f"{root}/data/middlebury2003/{s}/{f}").convert("L") for f in ("im2.png", "im6.png")]
    for s in ("cones", "teddy")
]
lefts, rights = [], []
for k in range(frames):
    l, r = pairs[(k // 25) % 2]
    x, y = (k % 25) * 2, (k % 25)
    for image, names, side in ((l, lefts, "l"), (r, rights, "r")):
        path = f"{work}/{side}{k:04}.png"
        image.crop((x, y, x + 400, y + 340)).save(path)
        names.append(path)
quote = lambda paths: ", ".join(f'"{p}"' for p in paths)
launch_file = f"{work}/soak.toml"
with open(launch_file, "w") as f:
    f.write(f'prefix = "soak{os.getpid()}/"\nlogs = "{work}/logs"\n')
    f.write(f'[[stage]]\nname = "l_eye"\nargs = [{quote(lefts)}, "--block", "4", "--hold"]\nmax_restarts = 100\n')
    f.write(f'[[stage]]\nname = "r_eye"\nargs = [{quote(rights)}, "--block", "4", "--hold"]\nmax_restarts = 100\n')
    f.write('[[stage]]\nname = "eyes"\nargs = ["--max-disparity", "16"]\nmax_restarts = 100\n')
    f.write(f'[[stage]]\nname = "build3d"\nargs = ["--block", "4", "--out", "{work}/out", "--per-frame", "--no-views", "--no-cloud"]\nmax_restarts = 100\n')

launch = subprocess.Popen([f"{root}/target/release/launch", "up", launch_file],
                          stderr=subprocess.PIPE, text=True, bufsize=1)
lines = []
import threading
threading.Thread(target=lambda: [lines.append(l.rstrip()) for l in launch.stderr], daemon=True).start()

def pids():
    found = {}
    for l in lines:
        m = re.match(r"launch: (\w+) started \(pid (\d+)\)", l)
        if m:
            found[m.group(1)] = int(m.group(2))
    return found

def built():
    return {int(m.group(1)) for l in lines if (m := re.match(r"launch: frame (\d+) built", l))}

def rss(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            return int(re.search(r"VmRSS:\s+(\d+)", f.read()).group(1))
    except (OSError, AttributeError):
        return None

rng = random.Random(seed)
memory = {}  # stage -> list of (frames built so far, kib)
kills = []
next_kill = 20
began = time.time()
while len(built()) < frames and time.time() - began < 3600:
    done = len(built())
    for stage, pid in pids().items():
        kib = rss(pid)
        if kib:
            memory.setdefault(stage, []).append((done, kib))
    if done >= next_kill and next_kill < frames:
        stage = rng.choice(["l_eye", "r_eye", "eyes", "build3d"])
        pid = pids()[stage]
        os.kill(pid, signal.SIGKILL)
        kills.append((next_kill, stage))
        next_kill += 20
    time.sleep(0.2)
elapsed = time.time() - began
time.sleep(1)
launch.send_signal(signal.SIGTERM)
launch.wait()
time.sleep(1)
got = built()
print(f"{len(got)} of {frames} frames built in {elapsed:.0f} s; missing: {sorted(set(range(frames)) - got)}")
print("kills (after frame, stage):", kills)
for l in lines:
    if "frame(s) built;" in l or "was dropped" in l or "fusion failed" in l:
        print(l)
for stage, samples in sorted(memory.items()):
    first = max((k for d, k in samples if d < 50), default=0)
    last = max((k for d, k in samples if d >= frames - 50), default=0)
    print(f"{stage}: resident memory, most over the first 50 frames {first} KiB, the last 50 {last} KiB ({100 * (last - first) / max(first, 1):+.1f} %)")
left = [p for p in os.listdir("/dev/shm") if f"soak{os.getpid()}" in p]
nodes = os.listdir("/tmp/iceoryx2/nodes") if os.path.isdir("/tmp/iceoryx2/nodes") else []
services = [p for p in (os.listdir("/tmp/iceoryx2/services") if os.path.isdir("/tmp/iceoryx2/services") else [])]
print(f"left after: /dev/shm {len(os.listdir('/dev/shm'))} entries ({len(left)} of this run's prefix), iceoryx2 nodes {len(nodes)}, services {len(services)}")
