"""``ctxmem serve``: the GUI in a browser, on a database or on the simulated demo household.

The server listens on 127.0.0.1 by default. Another address needs the user's access
code (``--token`` or ``$CTXMEM_TOKEN``); without one, ``serve`` refuses to start. The
robot-moving endpoints always need a code: when the user set none, ``serve`` makes
one for them alone. At start it prints the page's address with the code, as Jupyter
does; the code is never written anywhere else (the request log is off). SIGINT and
SIGTERM stop it cleanly (exit status 0).
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import secrets
import signal
import socket
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from ctxmem.cli.options import (
    add_int,
    add_new_database,
    add_perceiver,
    add_robot,
    check_robot,
    connect_robot_of,
    new_database_params,
    perceiver_of,
)
from ctxmem.exceptions import (
    ValidationError,
)

if TYPE_CHECKING:
    from ctxmem.gui.backend import Backend

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "TOKEN_ENV", "is_loopback", "register"]

#: Where ``ctxmem serve`` listens unless told otherwise.
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: The environment variable holding the user's access code.
TOKEN_ENV = "CTXMEM_TOKEN"
#: The names a server on a loopback address answers to.
_LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
_TOKEN_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-._~")


def register(subparsers: Any) -> None:
    """Add ``ctxmem serve`` to the ``ctxmem`` parser."""

    p = subparsers.add_parser(
        "serve",
        help="the GUI in a web browser (on a database, or the simulated demo home)",
        description="Serve the GUI: the camera view, the grocery list and why, teaching the "
        "places, your own list, and the robot's manual control, in a web browser. --demo "
        "is a simulated home with a simulated robot (nothing else needed); --db FILE is "
        "the database 'ctxmem run' patrols with (both may run at once). Listens on "
        f"{DEFAULT_HOST} unless --host says otherwise, which needs --token. Prints the "
        "page's address with its access code; stops on Ctrl-C (exit status 0). Needs "
        "pip install 'ctxmem[gui]'.",
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--db", metavar="FILE", help="the database (created if absent)")
    what.add_argument(
        "--demo", action="store_true", help="the paper's Exp. 1 home, simulated, to try it"
    )
    p.add_argument(
        "--host",
        default=DEFAULT_HOST,
        help="the address to listen on (default: %(default)s, this computer only; any other "
        "needs --token)",
    )
    add_int(
        p,
        "--port",
        0,
        65535,
        default=DEFAULT_PORT,
        help="the port (default: %(default)s; 0: any free one, shown at start)",
        metavar=None,
    )
    p.add_argument(
        "--token",
        metavar="CODE",
        help=f"the access code every change needs (default: ${TOKEN_ENV}; 8 to 256 letters, "
        "digits, '-', '.', '_', '~'); the robot's buttons always need one, made up when "
        "none is given",
    )
    add_int(
        p,
        "--seed",
        0,
        2**32 - 1,
        default=0,
        help="the demo's seed (default: %(default)s)",
        metavar=None,
    )
    p.add_argument(
        "--no-browser",
        action="store_true",
        help="do not open the page in a web browser (none is opened without a display)",
    )
    add_new_database(p)
    add_robot(p, navigation=True)
    _robot_optional(p)
    add_perceiver(p)
    p.set_defaults(func=_cmd_serve)


def _robot_optional(p: Any) -> None:
    """The robot's flags of ``ctxmem patrol``, but no robot unless ``--robot`` is given
    and ``--poses`` only to move it."""
    for action in p._actions:  # argparse has no public way to change a flag once added
        if action.dest == "robot":
            action.default = None
            action.help = (
                "the robot's binding (ros1), or your factory (poses, **options) -> "
                "RobotConnection; without it there is no robot (default: none)"
            )
        elif action.dest == "poses":
            action.required = False
            action.help = (
                "JSON (or YAML) mapping each place to its pose {x, y, yaw[, frame]}: "
                "needed to move the robot from the page"
            )


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this computer only (``localhost``, 127.0.0.0/8, ``::1``).

    Examples
    --------
    >>> is_loopback("127.0.0.1"), is_loopback("localhost"), is_loopback("0.0.0.0")
    (True, True, False)
    """
    if host.strip().lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _user_token(args: Any) -> str | None:

    given = args.token if args.token is not None else os.environ.get(TOKEN_ENV) or None
    if given is None:
        return None
    where = "'--token' option" if args.token is not None else f"${TOKEN_ENV} variable"
    if not 8 <= len(given) <= 256 or not set(given) <= _TOKEN_CHARS:
        raise ValidationError(
            f"The {where} must be 8 to 256 letters, digits, '-', '.', '_' or '~' (it goes "
            f"into the page's address). Got a code of {len(given)} characters that is not, "
            "instead."
        )
    return str(given)


def _check_args(args: Any) -> str | None:
    """Everything checked before anything starts; the user's token."""

    token = _user_token(args)
    if not args.host.strip():
        raise ValidationError("The '--host' option must be an address. Got '' instead.")
    if token is None and not is_loopback(args.host):
        raise ValidationError(
            f"The '--host' option {args.host!r} lets other computers reach the GUI, which "
            f"needs an access code: give '--token CODE' or set ${TOKEN_ENV} (or listen on "
            f"{DEFAULT_HOST}). Nothing was started."
        )
    if args.demo:
        robot_flags = [f for f, v in (("--robot", args.robot), ("--poses", args.poses)) if v]
        if robot_flags:
            raise ValidationError(
                f"The {robot_flags[0]!r} option is for a real robot; the demo has its own "
                "simulated one. Give '--db FILE' to use a robot."
            )
    elif args.poses is not None and args.robot is None:
        raise ValidationError(
            "The '--poses' option needs '--robot' (the robot those poses are for). "
            f"Got --poses {args.poses!r} alone instead."
        )
    return token


def _wants_perception(args: Any) -> bool:
    return (
        args.perceiver is not None
        or args.objects is not None
        or args.weights is not None
        or Path("objects.npz").is_file()
    )


def _database_path(db: str) -> str:
    from ctxmem.runtime import MEMORY

    path = Path(db)
    if not db.strip() or db == MEMORY or path.is_dir():
        raise ValidationError(f"The '--db' option must be a database file. Got {db!r} instead.")
    if not path.parent.is_dir():
        raise ValidationError(
            f"The '--db' option must be a file in an existing folder. Got {db!r} instead."
        )
    return db


def _backend(args: Any) -> Backend:
    """The demo, or the database with its robot and perception (checked before the robot
    is reached)."""
    from ctxmem.gui.backend import DatabaseBackend, DemoBackend

    perceiver = perceiver_of(args) if _wants_perception(args) else None
    params = new_database_params(args)
    if args.demo:
        if "storage" in params:
            raise ValidationError(
                "The '--storage' option names the storage of a new database; the demo's home "
                "has its own. Give '--db FILE' with it, or leave it out."
            )
        return DemoBackend(args.seed, perceiver=perceiver, **params)
    db = _database_path(args.db)
    poses = None
    if args.robot is not None:
        check_robot(args)
        if args.poses is not None:
            from ctxmem.robot.fetch_adapter import load_poses

            if not Path(args.poses).is_file():
                raise ValidationError(
                    "The '--poses' option must name a poses file (JSON or YAML). "
                    f"Got {args.poses!r}, which is not a file, instead."
                )
            poses = load_poses(args.poses)
    backend = DatabaseBackend(
        db, perceiver=perceiver, frame_timeout=args.frame_timeout, params=params
    )
    if args.robot is not None:
        try:
            backend.robot = connect_robot_of(args, poses)
        except BaseException:
            backend.close()
            raise
    return backend


def _bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host``:``port`` (bound here, so a taken port is one error
    line before anything is printed)."""

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as e:
        raise ValidationError(
            f"The '--host' option must be an address of this computer. Got {host!r}, which "
            f"cannot be resolved ({e.strerror}), instead."
        ) from None
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
        sock.listen(128)
    except OSError as e:
        sock.close()
        raise OSError(e.errno, f"cannot listen on {host} port {port}: {e.strerror}") from None
    sock.setblocking(False)
    return sock


def _has_display() -> bool:
    """Whether a graphical web browser can open here (not a text one in this terminal)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _url(host: str, port: int, token: str) -> str:
    shown = f"[{host}]" if ":" in host and not host.startswith("[") else host
    return f"http://{shown}:{port}/?token={token}"


class _Server:
    """uvicorn's server, stopped by SIGINT or SIGTERM with exit status 0 (uvicorn raises
    the signal again once it stopped, which would end the process with it)."""

    def __init__(self, app: Any, on_stop: Any) -> None:
        import uvicorn

        class Server(uvicorn.Server):
            @contextlib.contextmanager
            def capture_signals(self) -> Iterator[None]:
                if threading.current_thread() is not threading.main_thread():
                    yield
                    return

                def handler(signum: int, _frame: FrameType | None) -> None:
                    if self.should_exit and signum == signal.SIGINT:
                        self.force_exit = True
                    # From a thread of its own: on_stop takes locks the main thread may
                    # hold at the moment the signal lands, and none of them is reentrant.
                    threading.Thread(target=on_stop, name="ctxmem-gui-stop", daemon=True).start()
                    self.should_exit = True

                sigs = (signal.SIGINT, signal.SIGTERM)
                previous = {s: signal.signal(s, handler) for s in sigs}
                try:
                    yield
                finally:
                    for s, h in previous.items():
                        signal.signal(s, h)

        config = uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,  # a request's line would show the address's ?token=
            timeout_graceful_shutdown=3,
            lifespan="off",
        )
        self.server = Server(config)

    def run(self, sock: socket.socket) -> None:
        self.server.run(sockets=[sock])


def _cmd_serve(args: Any) -> int:
    from ctxmem._optional import require

    token = _check_args(args)
    require("uvicorn", "gui")
    from ctxmem.gui.app import create_app  # MissingDependencyError without the gui extra

    backend = _backend(args)
    try:
        sock = _bind(args.host, args.port)
        try:
            code = token if token is not None else secrets.token_urlsafe(24)
            hosts = _LOOPBACK_NAMES | {args.host} if is_loopback(args.host) else None
            app = create_app(backend, token=token, robot_token=code, hosts=hosts)
            port = sock.getsockname()[1]
            url = _url(args.host, port, code)
            print(f"ctxmem serve: {url}", flush=True)
            what = "the simulated demo home" if args.demo else args.db
            print(f"serving {what}; Ctrl-C stops it", flush=True)
            if not args.no_browser and _has_display():
                import webbrowser

                threading.Timer(1.0, webbrowser.open, (url,)).start()
            _Server(app, backend.events.close).run(sock)
        finally:
            sock.close()
    finally:
        backend.close()
    sys.stdout.flush()
    return 0
