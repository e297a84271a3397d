# `robot network configs/network/building.yaml`: seed 004's camera network on the simulated building, one process per
# camera agent over Zenoh (peers on 127.0.0.1, no multicast). Keys: docs/readme/network.md.
name: building
world: worlds/network/building.yaml
fps: 10.0
persistence: 10          # frames a marker pattern must last (seed: 10 frames at 15 fps)
key_file: null           # a file with the network's shared signing key; set it for any real deployment
cameras: []              # empty: every camera of the world file, simulated
zenoh:
  mode: peer
  host: 127.0.0.1        # loopback only; a real deployment listens on its LAN address
  base_port: 7460
  router: null           # e.g. tls/10.0.0.2:7447 to join sites through a Zenoh router
  config_file: null      # a Zenoh JSON5 file: TLS certificates, access control (docs/readme/network.md)
