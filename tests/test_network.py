"""Nothing sent anywhere: the commands run in a network namespace of their own (``unshare -rnm``: a user,
network and mount namespace, no privilege needed), where only the loopback exists and the resolver is a
listener of this test on 127.0.0.1:53 (``/etc/resolv.conf`` bind-mounted inside). Every name a process
looks up through the system resolver (Python's, Rust's, the C library's) reaches the listener; with
``strace`` installed, every ``connect`` is also logged. The test fails on any name looked up and on any
connection to an address that is not the loopback. Skipped where the kernel or the tools do not allow
such a namespace (the reason is printed)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES

# Runs inside the namespace: the loopback up, the resolver ours, the commands, then what was seen.
HARNESS = r'''
import fcntl, json, os, socket, struct, subprocess, sys, threading
work, commands = sys.argv[1], json.loads(sys.argv[2])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
flags = struct.unpack("16sH", fcntl.ioctl(s, 0x8913, struct.pack("16sH", b"lo", 0))[:18])[1]  # SIOCGIFFLAGS
fcntl.ioctl(s, 0x8914, struct.pack("16sH", b"lo", flags | 1))  # SIOCSIFFLAGS: IFF_UP
with open(os.path.join(work, "resolv.conf"), "w") as f:
    f.write("nameserver 127.0.0.1\noptions timeout:1 attempts:1\n")
subprocess.run(["mount", "--bind", os.path.join(work, "resolv.conf"), "/etc/resolv.conf"], check=True)
names = []
dns = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
dns.bind(("127.0.0.1", 53))

def serve():
    while True:
        data, peer = dns.recvfrom(4096)
        labels, i = [], 12
        while i < len(data) and data[i]:
            labels.append(data[i + 1:i + 1 + data[i]].decode("ascii", "replace"))
            i += 1 + data[i]
        names.append(".".join(labels))
        dns.sendto(data[:2] + b"\x81\x85" + data[4:6] + b"\x00\x00" * 3 + data[12:i + 5], peer)  # REFUSED

threading.Thread(target=serve, daemon=True).start()
results = []
for i, command in enumerate(commands):
    trace = os.path.join(work, f"trace{i}.txt")
    prefix = ["strace", "-f", "-qq", "-e", "trace=connect", "-o", trace] if shutil_which("strace") else []
    p = subprocess.run(prefix + command, capture_output=True, text=True, timeout=300)
    connects = open(trace).read().splitlines() if prefix else None
    results.append({"command": command, "rc": p.returncode, "stderr": p.stderr[-2000:], "connects": connects})
print(json.dumps({"names": names, "results": results}))
'''
HARNESS = "import shutil\nshutil_which = shutil.which\n" + HARNESS


def _namespace_problem() -> str | None:
    if not sys.platform.startswith("linux"):
        return "network namespaces are Linux's"
    for tool in ("unshare", "mount"):
        if shutil.which(tool) is None:
            return f"no `{tool}` on this machine"
    p = subprocess.run(["unshare", "-rnm", "true"], capture_output=True, text=True)
    if p.returncode != 0:
        return f"`unshare -rnm` is not allowed here: {p.stderr.strip()}"
    return None


def _foreign(line: str) -> bool:
    """A ``connect`` in strace's log to an internet address that is not the loopback."""
    if "sa_family=AF_INET6" in line:
        return 'inet_pton(AF_INET6, "::1"' not in line
    if "sa_family=AF_INET" in line:
        return 'inet_addr("127.' not in line
    return False


def test_no_command_looks_up_a_name_or_connects_outside(tmp_path):
    problem = _namespace_problem()
    if problem:
        pytest.skip(problem)
    shutil.copytree(EXAMPLES / "annexe-a", tmp_path / "annexe-a")
    program = tmp_path / "annexe-a" / "simplifie.lmo"
    bin_dir = Path(sys.executable).parent
    lmobjc = [sys.executable, "-c", "from lmobj.compiler.cli import lmobjc_main; raise SystemExit(lmobjc_main())"]
    lmobj = [sys.executable, "-c", "from lmobj.compiler.cli import lmobj_main; raise SystemExit(lmobj_main())"]
    commands = [
        lmobjc + [str(program), "-o", str(tmp_path / "s.lm")],
        lmobj + ["run", str(program), "--rerun", str(tmp_path / "s.rrd"), "--report", str(tmp_path / "r.json")],
        lmobj + ["run", str(tmp_path / "s.lm"), "--trials", "2", "--jobs", "2", "--uncertainty", "0.5,0.5"],
    ]
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "FORCE_RERUN_ANALYTICS")}  # as a user's
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    p = subprocess.run(["unshare", "-rnm", sys.executable, "-c", HARNESS, str(tmp_path), json.dumps(commands)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    seen = json.loads(p.stdout.strip().splitlines()[-1])
    for r in seen["results"]:
        assert r["rc"] == 0, (r["command"], r["stderr"])
        foreign = [line for line in r["connects"] or [] if _foreign(line)]
        assert not foreign, (r["command"], foreign)
    assert seen["names"] == [], f"names looked up: {seen['names']}"
    assert (tmp_path / "s.rrd").stat().st_size > 0 and json.loads((tmp_path / "r.json").read_text())["status"] == "ok"


def test_the_connect_filter_tells_the_loopback_from_the_rest():
    assert _foreign('123 connect(3, {sa_family=AF_INET, sin_port=htons(443), sin_addr=inet_addr("35.1.2.3")}, 16)')
    assert not _foreign('123 connect(3, {sa_family=AF_INET, sin_port=htons(9876), '
                        'sin_addr=inet_addr("127.0.0.1")}, 16)')
    assert _foreign('1 connect(3, {sa_family=AF_INET6, sin6_port=htons(53), inet_pton(AF_INET6, "2001:db8::1", '
                    '&sin6_addr)}, 28)')
    assert not _foreign('1 connect(3, {sa_family=AF_UNIX, sun_path="/run/x"}, 110)')
