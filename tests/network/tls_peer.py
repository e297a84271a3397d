"""One Zenoh session in its own process for the TLS / access-control tests (Zenoh's threads stay out of pytest).

Reads a JSON job: {"config": <Zenoh JSON5 text or null>, "secure": {config_file, certs, name, listen,
connect, access_control} or null, "puts": [key, ...], "payloads": {key: hex} (default b"x"), "listen": "key/**", "seconds": S}. Subscribes,
puts every key every 50 ms for S seconds (bounded), then prints a line `ready` once open and {"peers": n, "heard": [keys], "payloads": {key: hex}} as JSON.
"""

import json
import sys
import threading
import time

import zenoh

from network.certs import secure_session_config


def main() -> None:
    job = json.loads(sys.argv[1])
    if job.get("secure"):
        conf = secure_session_config(**job["secure"])
    else:
        conf = zenoh.Config.from_json5(job["config"])
    heard: dict[str, str] = {}
    payloads = {k: bytes.fromhex(h) for k, h in job.get("payloads", {}).items()}
    lock = threading.Lock()

    def on(sample) -> None:
        with lock:
            heard[str(sample.key_expr)] = sample.payload.to_bytes().hex()

    peers = 0
    try:
        session = zenoh.open(conf)
    except Exception as e:  # an unusable config is an answer, not a crash
        print(json.dumps({"peers": 0, "heard": [], "payloads": {}, "error": str(e)}))
        return
    sub = session.declare_subscriber(job["listen"], on)
    print("ready", flush=True)  # listening: the test starts the connecting peers only now
    end = time.monotonic() + float(job["seconds"])
    while time.monotonic() < end:
        peers = max(peers, len(list(session.info.peers_zid())))
        for k in job["puts"]:
            session.put(k, payloads.get(k, b"x"))
        time.sleep(0.05)
    with lock:
        got = dict(heard)
    sub.undeclare()
    session.close()
    print(json.dumps({"peers": peers, "heard": sorted(got), "payloads": got}))


if __name__ == "__main__":
    main()
