"""What discovery costs the world's participant as N grows: bare rclpy, the launch's process layout.

    PYTHONPATH=<tree> python docs/scripts/discovery_cost.py --sensors 500,1000,2000
    PYTHONPATH=<tree> python docs/scripts/discovery_cost.py --sensors 4000 --discovery server \
        --peers 8 --world-processes 8

For each N, two *peer* processes stand in for the workers: N/2 rclpy nodes each, every node with an rx
reader and a tx writer on its own topics and nothing else (no parameter services, ``/rosout``,
``/parameter_events`` or type description service), as the hosted sensors announce with the detection
inside the rx. Once both peers have made their nodes, the *world* process makes
one node with the N rx writers and then the N raw tx readers, and waits until every one of its endpoints
is matched. ``--peers`` and ``--world-processes`` shard either side (each process a share of the sensors'
topics), ``--discovery server`` makes every process a client of one Fast DDS Discovery Server. Printed per N
as one JSON line: the world's endpoint creation and matching wall time and its
CPU time (all threads), each peer's node creation time and CPU time, and the 1-minute load. The Fast DDS
profile is the launcher's tuned one (``swarmnav.launch.launcher.use_tuned_dds_profile``) unless
``FASTRTPS_DEFAULT_PROFILES_FILE`` is set. Each N runs on a ROS domain leased as a launch leases one.

No logic runs in any process: what it measures is rclpy, rmw_fastrtps and Fast DDS alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def _qos():
    from msgs_json.ros import SENSOR_QOS  # the sensors' QoS, as in a launch

    return SENSOR_QOS


def _peer(first: int, stop: int, domain: int, ready: str) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    class Unannounced:
        def publish(self, _msg) -> None:
            return None

    class SwarmOnlyNode(Node):
        # What sensor_agent.node.SensorAgentNode(swarm_only=True) leaves out: the /parameter_events writer.
        def create_publisher(self, msg_type, topic, *args, **kwargs):
            if topic == "/parameter_events":
                return Unannounced()
            return super().create_publisher(msg_type, topic, *args, **kwargs)

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[])
    qos = _qos()
    t0 = time.perf_counter()
    nodes = []
    for i in range(first, stop):
        node = SwarmOnlyNode(f"sensor_{i}", context=ctx, start_parameter_services=False, enable_rosout=False,
                             parameter_overrides=[Parameter("start_type_description_service", value=False)])
        node.create_subscription(String, f"sensors/s{i}/rx", lambda _m: None, qos, raw=True)
        node.create_publisher(String, f"sensors/s{i}/tx", qos)
        nodes.append(node)
    with open(ready + ".tmp", "w") as fh:
        json.dump({"create_s": round(time.perf_counter() - t0, 2), "cpu_s": round(time.process_time(), 2)}, fh)
    os.replace(ready + ".tmp", ready)
    sys.stdin.read()  # until the parent closes the pipe


def _world(first: int, stop: int, domain: int, timeout: float) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from std_msgs.msg import String

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[])
    qos = _qos()
    node = Node(f"world_sim_{first}", context=ctx, start_parameter_services=False, enable_rosout=False)
    c0, t0 = time.process_time(), time.perf_counter()
    pubs = [node.create_publisher(String, f"sensors/s{i}/rx", qos) for i in range(first, stop)]
    t_pubs = time.perf_counter()
    subs = [node.create_subscription(String, f"sensors/s{i}/tx", lambda _m: None, qos, raw=True)
            for i in range(first, stop)]
    t_subs = time.perf_counter()
    c_created = time.process_time()
    while time.perf_counter() - t0 < timeout:
        if all(p.get_subscription_count() > 0 for p in pubs) and all(s.get_publisher_count() > 0 for s in subs):
            break
        time.sleep(0.05)
    else:
        raise SystemExit(f"discovery_cost: sensors {first}..{stop - 1}: not all endpoints matched within {timeout:g} s")
    return {"writers_s": round(t_pubs - t0, 2), "readers_s": round(t_subs - t_pubs, 2),
            "matched_s": round(time.perf_counter() - t0, 2), "create_cpu_s": round(c_created - c0, 2),
            "cpu_s": round(time.process_time() - c0, 2)}


def _shares(n: int, k: int) -> list[tuple[int, int]]:
    return [(j * n // k, (j + 1) * n // k) for j in range(k)]


def measure(n: int, domain: int, timeout: float, *, peers: int = 2, world_processes: int = 1) -> dict:
    """One N: ``peers`` processes of N/peers sensor nodes, then the world's 2N endpoints over
    ``world_processes`` processes (each the rx writers and tx readers of its share); the figures as a dict."""
    with tempfile.TemporaryDirectory(prefix="swarmnav-discovery-cost-") as tmp:
        ready = [os.path.join(tmp, f"peer{k}.json") for k in range(peers)]
        procs = [subprocess.Popen([sys.executable, __file__, "--peer", str(a), str(b), str(domain), ready[k]],
                                  stdin=subprocess.PIPE) for k, (a, b) in enumerate(_shares(n, peers))]
        try:
            t0 = time.perf_counter()
            while not all(os.path.exists(r) for r in ready):
                if any(p.poll() is not None for p in procs):
                    raise SystemExit(f"discovery_cost: N = {n}: a peer process exited")
                if time.perf_counter() - t0 > timeout:
                    raise SystemExit(f"discovery_cost: N = {n}: the peers did not make their nodes in {timeout:g} s")
                time.sleep(0.05)
            peer_figures = []
            for r in ready:
                with open(r) as fh:
                    peer_figures.append(json.load(fh))
            load = os.getloadavg()[0]
            t1 = time.perf_counter()
            worlds = [subprocess.Popen([sys.executable, __file__, "--world", str(a), str(b), str(domain), str(timeout)],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                      for a, b in _shares(n, world_processes)]
            world_figures = []
            for w in worlds:
                out, err = w.communicate()
                if w.returncode != 0:
                    last = err.strip().splitlines()[-1] if err.strip() else "discovery_cost: a world process failed"
                    raise SystemExit(last)
                world_figures.append(json.loads(out.strip().splitlines()[-1]))
            matched = time.perf_counter() - t1
        finally:
            for p in procs:
                p.stdin.close()
                p.kill()
                p.wait()
    return {"n_sensors": n, "peers": peers, "world_processes": world_processes, "all_matched_s": round(matched, 2),
            "world_cpu_s": round(sum(w["cpu_s"] for w in world_figures), 2),
            "peer_cpu_s": round(sum(p["cpu_s"] for p in peer_figures), 2),
            "world": world_figures, "peer": peer_figures, "load_1min": round(load, 1)}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--peer"]:
        _peer(int(argv[1]), int(argv[2]), int(argv[3]), argv[4])
        return 0
    if argv[:1] == ["--world"]:
        print(json.dumps(_world(int(argv[1]), int(argv[2]), int(argv[3]), float(argv[4]))))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sensors", default="500,1000,2000", help="N, comma-separated (default 500,1000,2000)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds each phase may take (default 600)")
    parser.add_argument("--peers", type=int, default=2, help="processes hosting the sensor nodes (default 2)")
    parser.add_argument("--world-processes", type=int, default=1,
                        help="processes sharing the world's endpoints, each a share of the sensors (default 1)")
    parser.add_argument("--discovery", choices=("simple", "server"), default="simple",
                        help="simple discovery, or a Fast DDS Discovery Server for every process")
    args = parser.parse_args(argv)
    for name in ("peers", "world_processes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')}: must be >= 1, got {getattr(args, name)}")
    try:
        sizes = [int(s) for s in args.sensors.split(",")]
    except ValueError:
        parser.error(f"--sensors: expected integers separated by commas, got {args.sensors!r}")
    if any(n < 2 for n in sizes):
        parser.error(f"--sensors: each N must be >= 2, got {args.sensors!r}")
    if not os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        from swarmnav.launch.launcher import use_tuned_dds_profile

        use_tuned_dds_profile()
    from swarmnav.launch.discovery import SERVER_ENV, DiscoveryServer
    from swarmnav.launch.domains import lease_domain

    for n in sizes:
        with lease_domain(os.getpid() % 200) as lease:
            if args.discovery == "server":
                with DiscoveryServer() as server:
                    os.environ[SERVER_ENV] = server.address  # every process below is its client
                    row = measure(n, lease.id, args.timeout, peers=args.peers, world_processes=args.world_processes)
                del os.environ[SERVER_ENV]
            else:
                row = measure(n, lease.id, args.timeout, peers=args.peers, world_processes=args.world_processes)
            row["discovery"] = args.discovery
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
