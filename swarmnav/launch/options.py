"""The options of one ``swarmnav launch``, checked once: :class:`LaunchOptions`.

The command line builds them from its arguments (:meth:`LaunchOptions.from_args`, flags from
:func:`add_launch_arguments`); :func:`swarmnav.launch.launcher.launch` takes them as they are. A check that
fails is a one-line :class:`LaunchOptionError` naming the field (``processes: ...``); the command line
shows its ``cli_message``, which names the flag (``--processes: ...``).

The ROS domain and discovery come from the user's environment as in any ROS 2 program: ``--domain-id``, else
``$ROS_DOMAIN_ID`` (:func:`domain_from_env`), else one picked per launch. The discovery variables
(``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``, ``ROS_LOCALHOST_ONLY``) are not reimplemented: rcl
reads them from the environment when each context starts (the launcher's and every worker's, which inherit
it); :class:`RosDiscovery` only checks them up front, because rcl takes a misspelt range for LOCALHOST with
a log warning, and describes them for the start line and results.json.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from typing import Any, Mapping

from msgs_json.domain import DOMAIN_ENV, domain_from_env as read_domain
from swarmnav.cli_common import CliError, add_mission_output_arguments, add_scenario_arguments
from world_sim.ros.timeouts import AUTO

__all__ = ["LaunchOptions", "LaunchOptionError", "add_launch_arguments", "add_discovery_arguments", "RosDiscovery", "domain_from_env",
           "DOMAIN_ENV", "DISCOVERY_ENV", "DISCOVERY_RANGES", "DOMAIN_SOURCES"]

#: The discovery variables rcl reads when a context starts (Jazzy).
DISCOVERY_ENV = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY")
#: The values rcl accepts for ROS_AUTOMATIC_DISCOVERY_RANGE; unset or empty means SUBNET in Jazzy.
DISCOVERY_RANGES = ("SUBNET", "LOCALHOST", "OFF", "SYSTEM_DEFAULT")
#: Where a launch's domain came from: the option (``--domain-id`` / ``domain_id``), the environment, or picked.
DOMAIN_SOURCES = ("option", DOMAIN_ENV, "picked")
# RMW_DISCOVERY_OPTIONS_STATIC_PEERS_MAX_LENGTH is 256 with the terminating NUL; rcl skips a longer peer
# with a log warning.
_MAX_PEER = 255


class LaunchOptionError(ValueError):
    """A launch option out of range (one line naming the field); ``cli_message`` names the flag instead."""

    def __init__(self, message: str, cli_message: str | None = None) -> None:
        super().__init__(message)
        self.cli_message = message if cli_message is None else cli_message


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def domain_from_env(env: Mapping[str, str] | None = None) -> int | None:
    """:func:`msgs_json.domain.domain_from_env`, its error a :class:`LaunchOptionError`."""
    try:
        return read_domain(env)
    except ValueError as exc:
        raise LaunchOptionError(str(exc)) from None


@dataclass(frozen=True, kw_only=True)
class RosDiscovery:
    """The discovery settings of an environment, as rcl will read them (checked, not applied: rcl applies them).

    Parameters
    ----------
    range : str, optional
        ``ROS_AUTOMATIC_DISCOVERY_RANGE``, one of :data:`DISCOVERY_RANGES`; None when unset (SUBNET).
    static_peers : tuple of str
        ``ROS_STATIC_PEERS`` split on ``;`` (empty entries dropped, as rcutils_split does).
    localhost_only : bool, optional
        ``ROS_LOCALHOST_ONLY`` (deprecated in Jazzy, still honoured: when 1, rcl ignores the range and the
        static peers); None when unset.
    """

    range: str | None = None
    static_peers: tuple[str, ...] = ()
    localhost_only: bool | None = None

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> RosDiscovery:
        """Read and check the discovery variables of ``env`` (default: this process's environment).

        Raises
        ------
        LaunchOptionError
            A value rcl would not take as meant (one line naming the variable).
        """
        env = os.environ if env is None else env
        text = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "")
        if text and text not in DISCOVERY_RANGES:
            raise LaunchOptionError(f"ROS_AUTOMATIC_DISCOVERY_RANGE: must be SUBNET, LOCALHOST, OFF or "
                                    f"SYSTEM_DEFAULT, got {text!r}")
        peers = tuple(p for p in env.get("ROS_STATIC_PEERS", "").split(";") if p)
        for peer in peers:
            if peer != peer.strip() or not peer.strip() or any(c.isspace() for c in peer) or len(peer) > _MAX_PEER:
                raise LaunchOptionError(f"ROS_STATIC_PEERS: expected host names or addresses (at most {_MAX_PEER} "
                                        f"characters, no spaces) separated by ';', got {peer!r}")
        only = env.get("ROS_LOCALHOST_ONLY", "")
        if only not in ("", "0", "1"):
            raise LaunchOptionError(f"ROS_LOCALHOST_ONLY: must be 0 or 1, got {only!r}")
        return cls(range=text or None, static_peers=peers, localhost_only=None if only == "" else only == "1")

    @property
    def effective_range(self) -> str:
        """The range rcl uses: LOCALHOST under ROS_LOCALHOST_ONLY=1, else the variable's, else SUBNET."""
        if self.localhost_only:
            return "LOCALHOST"
        return self.range or "SUBNET"

    def describe(self) -> str:
        """One phrase for the start line: ``discovery range LOCALHOST, static peers a;b``."""
        if self.localhost_only:
            ignored = [n for n, v in (("ROS_AUTOMATIC_DISCOVERY_RANGE", self.range),
                                      ("ROS_STATIC_PEERS", self.static_peers)) if v]
            return ("discovery localhost only (ROS_LOCALHOST_ONLY=1, deprecated"
                    + (f"; {' and '.join(ignored)} ignored)" if ignored else ")"))
        line = f"discovery range {self.range}" if self.range else "discovery range SUBNET (default)"
        if self.static_peers:
            peers = ";".join(self.static_peers)
            line += f", static peers {peers}" + (" (ignored with range OFF)" if self.range == "OFF" else "")
        return line

    def to_dict(self) -> dict[str, Any]:
        """results.json's ``launch.discovery``: the variables as read and the range in effect."""
        return {"range": self.range, "static_peers": list(self.static_peers), "localhost_only": self.localhost_only,
                "effective_range": self.effective_range}


@dataclass(frozen=True, kw_only=True)
class LaunchOptions:
    """How to run a mission as a ROS 2 system (everything but the scenario and the output files).

    Parameters
    ----------
    lockstep : bool
        Close each epoch when every sensor answered (reproduces ``swarmnav run`` bit for bit) rather
        than at ``epoch_rate_hz``.
    epoch_rate_hz : float
        Epochs per second without lockstep (> 0).
    processes : int
        Worker processes hosting the sensors (>= 1).
    domain_id : int, optional
        ROS domain in [0, 232]; default :func:`swarmnav.launch.launcher.pick_domain_id` (the API does not read
        ``$ROS_DOMAIN_ID``: :meth:`from_args` does).
    domain_source : {"option", "ROS_DOMAIN_ID"}
        Where ``domain_id`` came from, for the start line and results.json (without a ``domain_id`` the
        source is "picked").
    discovery_timeout : float, optional
        Seconds to wait for every sensor's epoch-0 tx (0: forever); default (None) auto: the world waits
        while discovery progresses and gives up after max(60, N / 10) s without a further sensor
        (:mod:`world_sim.ros.timeouts`), see :meth:`discovery_timeout_for`.
    restart : {"never", "on-failure"}
        What to do when a worker exits during the mission.
    max_restarts : int
        Restarts allowed per worker with ``restart="on-failure"``.
    missing_tx : {"drop", "last"}
        Without lockstep, what the world sends for a sensor whose tx missed its epoch.
    dds_profile : {"tuned", "default"}
        "tuned": larger shared-memory segments and a faster heartbeat for Fast DDS (see
        :func:`swarmnav.launch.launcher.use_tuned_dds_profile`), unless ``FASTRTPS_DEFAULT_PROFILES_FILE``
        is set already.
    auth : bool
        Sign and verify every message (default). False: unsigned.
    key_file : str, optional
        The swarm key to use (read here, so that a bad file is an error before anything starts); default
        a fresh one per run in a temporary file removed at the end. Not with ``auth=False``.
    worker_loss : {"fail", "continue"}
        A worker that exits for good (not restarted) ends the mission, or its sensors are marked dead.
    failures : {"radio", "crash"}
        How ``failure_fraction`` fails sensors: simulated by the world's radio (as ``swarmnav run``), or
        for real (:func:`swarmnav.launch.workers.crash_ids` go silent at ``failure_epoch`` and their nodes
        are destroyed).
    dead_after : float, optional
        Seconds a sensor may keep the world waiting before it is marked dead (>= 0; 0 = never); default
        (None) auto: max(10, N / 100, 3 x the median epoch so far) (:func:`world_sim.ros.timeouts.auto_dead_after`).
    workers : {"local", "remote"}
        "local": ``processes`` worker subprocesses host the sensors; "remote": none, the sensors come from
        ``swarmnav worker`` processes started by hand (on this or other hosts), and the launch waits for
        them as it waits for local ones. Needs ``key_file`` or ``auth=False``: the workers must hold the key.
    discovery : {"simple", "server"}
        DDS discovery: the simple (multicast) protocol, or a Fast DDS Discovery Server that the launch
        starts and stops (:mod:`swarmnav.launch.discovery`), its clients told by ``ROS_DISCOVERY_SERVER``.
    discovery_server : str, optional
        With ``discovery="server"``: ``ADDRESS:PORT`` the server listens on (default 127.0.0.1 and a free
        port); remote workers are given the same (``swarmnav worker --discovery-server``).
    detect_in_rx : bool
        The world sends each epoch's detection inside the sensor's rx: one message per sensor and epoch
        instead of two, and no detect writers (the default; the mission is the same; see DESIGN, Transport).
        False: the two-message transport, a ``detect`` topic per sensor.
    relays : int
        Radio relay processes (:mod:`world_sim.relay`) that hold the sensors' topics for the world, each
        for N/R sensors, batched to and from the world over two topics (0: none, the world holds all 2N
        endpoints itself). They spread the world's discovery and radio work over processes; the mission is
        the same.

    Raises
    ------
    LaunchOptionError
        An option out of range.
    msgs_json.AuthError
        ``key_file`` cannot be read or holds no valid key.
    """

    lockstep: bool = True
    epoch_rate_hz: float = 10.0
    processes: int = 2
    domain_id: int | None = None
    domain_source: str = "option"
    discovery_timeout: float | None = None
    restart: str = "never"
    max_restarts: int = 3
    missing_tx: str = "drop"
    dds_profile: str = "tuned"
    auth: bool = True
    key_file: str | None = None
    worker_loss: str = "fail"
    failures: str = "radio"
    dead_after: float | None = None
    workers: str = "local"
    discovery: str = "simple"
    discovery_server: str | None = None
    detect_in_rx: bool = True
    relays: int = 0

    def __post_init__(self) -> None:
        # The order is that of the checks the command line made first, then those of launch() and the
        # world node, so that each path reports the first bad option it always did.
        if not _is_int(self.processes) or self.processes < 1:
            raise LaunchOptionError(f"processes: must be an integer >= 1, got {self.processes!r}",
                                    f"--processes: must be >= 1, got {self.processes}")
        if not (isinstance(self.epoch_rate_hz, (int, float)) and self.epoch_rate_hz > 0):
            raise LaunchOptionError(f"epoch_rate_hz: must be > 0, got {self.epoch_rate_hz!r}",
                                    f"--epoch-rate: must be > 0, got {self.epoch_rate_hz}")
        if self.restart not in ("never", "on-failure"):
            raise LaunchOptionError(f"restart: must be 'never' or 'on-failure', got {self.restart!r}")
        if self.domain_id is not None and not (_is_int(self.domain_id) and 0 <= self.domain_id <= 232):
            raise LaunchOptionError(f"domain_id: must be an integer in [0, 232], got {self.domain_id!r}",
                                    f"--domain-id: must be in [0, 232], got {self.domain_id}")
        if self.domain_source not in DOMAIN_SOURCES[:2]:
            raise LaunchOptionError(f"domain_source: must be 'option' or {DOMAIN_ENV!r}, got {self.domain_source!r}")
        if self.dds_profile not in ("tuned", "default"):
            raise LaunchOptionError(f"dds_profile: must be 'tuned' or 'default', got {self.dds_profile!r}")
        if self.worker_loss not in ("fail", "continue"):
            raise LaunchOptionError(f"worker_loss: must be 'fail' or 'continue', got {self.worker_loss!r}")
        if self.failures not in ("radio", "crash"):
            raise LaunchOptionError(f"failures: must be 'radio' or 'crash', got {self.failures!r}")
        if self.key_file is not None and not self.auth:
            raise LaunchOptionError("key_file: given with auth=False", "--key: cannot be combined with --no-auth")
        if self.dead_after is not None and not (isinstance(self.dead_after, (int, float)) and self.dead_after >= 0):
            raise LaunchOptionError(f"dead_after: must be >= 0 (0 = never), got {self.dead_after!r}",
                                    f"--dead-after: must be >= 0, got {self.dead_after}")
        if self.discovery_timeout is not None and not (isinstance(self.discovery_timeout, (int, float))
                                                       and self.discovery_timeout >= 0):
            raise LaunchOptionError(f"discovery_timeout: must be >= 0 (0 = forever), got {self.discovery_timeout!r}",
                                    f"--discovery-timeout: must be >= 0, got {self.discovery_timeout}")
        if self.missing_tx not in ("drop", "last"):
            raise LaunchOptionError(f"missing_tx: must be 'drop' or 'last', got {self.missing_tx!r}")
        if self.workers not in ("local", "remote"):
            raise LaunchOptionError(f"workers: must be 'local' or 'remote', got {self.workers!r}")
        if self.workers == "remote" and self.auth and self.key_file is None:
            raise LaunchOptionError("workers: 'remote' needs key_file or auth=False (the workers must hold the key)",
                                    "--workers remote: give --key FILE (the key file the workers get too) or "
                                    "--no-auth")
        if self.discovery not in ("simple", "server"):
            raise LaunchOptionError(f"discovery: must be 'simple' or 'server', got {self.discovery!r}")
        if not _is_int(self.relays) or self.relays < 0:
            raise LaunchOptionError(f"relays: must be an integer >= 0 (0 = none), got {self.relays!r}",
                                    f"--relays: must be >= 0, got {self.relays}")
        if self.discovery_server is not None:
            from swarmnav.launch.discovery import parse_server  # standard library only

            if self.discovery != "server":
                raise LaunchOptionError("discovery_server: given without discovery='server'",
                                        "--discovery-server: give it with --discovery server")
            try:
                parse_server(self.discovery_server)
            except ValueError as exc:
                raise LaunchOptionError(f"discovery_server: {exc}", f"--discovery-server: {exc}") from None
        if self.key_file is not None:
            # Imported here for start-up speed: the msgs_json package loads the ROS message classes.
            from msgs_json.keys import load_swarm_key

            load_swarm_key(self.key_file)  # a bad key is a one-line error now, not a traceback from a worker

    def discovery_timeout_for(self, n_sensors: int) -> float:
        """The world's ``discovery_timeout`` parameter: the option, or -1 (auto; the patience then
        :func:`world_sim.ros.timeouts.discovery_patience` of ``n_sensors``)."""
        return AUTO if self.discovery_timeout is None else float(self.discovery_timeout)

    @property
    def dead_after_parameter(self) -> float:
        """The world's ``dead_after`` parameter: the option, or -1 (auto)."""
        return AUTO if self.dead_after is None else float(self.dead_after)

    @property
    def resolved_domain_source(self) -> str:
        """One of :data:`DOMAIN_SOURCES`: ``domain_source``, or "picked" without a ``domain_id``."""
        return "picked" if self.domain_id is None else self.domain_source

    @classmethod
    def from_args(cls, args: argparse.Namespace, env: Mapping[str, str] | None = None) -> LaunchOptions:
        """The options that the flags of :func:`add_launch_arguments` describe; a bad one is a CliError.

        Without ``--domain-id`` the domain is ``$ROS_DOMAIN_ID`` of ``env`` (default: this process's
        environment), if set; the discovery variables of ``env`` are checked too.
        """
        from msgs_json import AuthError  # start-up speed, as above

        try:
            domain_id, source = args.domain_id, "option"
            if domain_id is None:
                domain_id, source = domain_from_env(env), DOMAIN_ENV
            RosDiscovery.from_env(env)
            return cls(lockstep=args.lockstep, epoch_rate_hz=args.epoch_rate, processes=args.processes,
                       domain_id=domain_id, domain_source=source if domain_id is not None else "option",
                       discovery_timeout=args.discovery_timeout, restart=args.restart,
                       missing_tx=args.missing_tx, dds_profile=args.dds_profile, auth=not args.no_auth,
                       key_file=args.key, worker_loss=args.worker_loss, failures=args.failures,
                       dead_after=args.dead_after, workers=args.workers, discovery=args.discovery,
                       discovery_server=args.discovery_server, detect_in_rx=args.detect_in_rx,
                       relays=args.relays)
        except LaunchOptionError as exc:
            raise CliError(exc.cli_message) from None
        except AuthError as exc:
            raise CliError(str(exc)) from None


def add_launch_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``swarmnav launch``: --scenario/--set/--seed, the :class:`LaunchOptions` and the outputs."""
    add_scenario_arguments(p)
    p.add_argument("--lockstep", action=argparse.BooleanOptionalAction, default=False,
                   help="close each epoch when every sensor answered: reproduces `swarmnav run` exactly "
                        "(default: wall-clock epochs at --epoch-rate)")
    p.add_argument("--epoch-rate", type=float, default=10.0, metavar="HZ",
                   help="epochs per second without --lockstep (default 10)")
    p.add_argument("--processes", type=int, default=2, metavar="P",
                   help="worker processes hosting the sensors (default 2)")
    p.add_argument("--domain-id", type=int, default=None, metavar="D",
                   help="ROS domain (default: $ROS_DOMAIN_ID, else picked in 100-199 from the seed and the pid, "
                        "and leased so that no other launch on this machine takes it); "
                        "$ROS_AUTOMATIC_DISCOVERY_RANGE, $ROS_STATIC_PEERS and $ROS_LOCALHOST_ONLY apply as in "
                        "any ROS 2 program")
    p.add_argument("--discovery-timeout", type=float, default=None, metavar="S",
                   help="seconds to wait for every sensor to appear (0 = forever; default auto: wait while "
                        "sensors keep appearing, give up after max(60, N/10) s without a new one)")
    p.add_argument("--restart", choices=("never", "on-failure"), default="never",
                   help="restart a worker that dies (its sensors resume from belief 0)")
    p.add_argument("--missing-tx", choices=("drop", "last"), default="drop",
                   help="without --lockstep, a tx that missed its epoch: drop the sender from the next rx, "
                        "or send its last belief")
    p.add_argument("--dds-profile", choices=("tuned", "default"), default="tuned",
                   help="Fast DDS settings: tuned (big shared-memory segments, 100 ms heartbeat; default) or "
                        "the library defaults; $FASTRTPS_DEFAULT_PROFILES_FILE wins over both")
    p.add_argument("--key", metavar="FILE", default=None,
                   help="swarm key file (`swarmnav keygen`); default: a fresh key for this run, removed at the end")
    p.add_argument("--no-auth", action="store_true", help="unsigned messages (no HMAC)")
    p.add_argument("--worker-loss", choices=("fail", "continue"), default="fail",
                   help="a worker that exits for good (not restarted): end the mission (default), or go on "
                        "with its sensors marked dead")
    p.add_argument("--failures", choices=("radio", "crash"), default="radio",
                   help="failure_fraction as the radio failure of `swarmnav run` (default), or real crashes: "
                        "those sensors' nodes are destroyed at failure_epoch and the world must notice")
    p.add_argument("--detect-in-rx", action=argparse.BooleanOptionalAction, default=True,
                   help="send each epoch's detection inside the sensor's rx: one message per sensor and epoch "
                        "(default); --no-detect-in-rx: the two-message transport, a detect topic per sensor "
                        "(the same mission)")
    p.add_argument("--relays", type=int, default=0, metavar="R",
                   help="radio relay processes that hold the sensors' topics for the world, N/R sensors each "
                        "(default 0: the world holds them all); spreads discovery and the radio over processes")
    p.add_argument("--dead-after", type=float, default=None, metavar="S",
                   help="seconds a sensor may keep the world waiting before it is marked dead (0 = never; "
                        "default auto: max(10, N/100, 3 x the median epoch so far))")
    p.add_argument("--workers", choices=("local", "remote"), default="local",
                   help="local: --processes worker processes host the sensors (default); remote: none, start "
                        "`swarmnav worker --ids A-B` by hand on any host of the domain (needs --key or --no-auth)")
    add_discovery_arguments(p)
    add_mission_output_arguments(p)


def add_discovery_arguments(p: argparse.ArgumentParser) -> None:
    """--discovery and --discovery-server, shared by ``launch`` and ``worker``."""
    p.add_argument("--discovery", choices=("simple", "server"), default="simple",
                   help="DDS discovery: simple (multicast; default) or a Fast DDS Discovery Server (the launch "
                        "starts and stops it; its clients get ROS_DISCOVERY_SERVER)")
    p.add_argument("--discovery-server", metavar="ADDRESS:PORT", default=None,
                   help="with --discovery server: where the server listens (launch; default 127.0.0.1 and a free "
                        "port) or is (worker; default $ROS_DISCOVERY_SERVER)")
