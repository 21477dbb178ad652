"""A real OpenSSH server on 127.0.0.1 for the SSH tests.

It runs ``sshd -D`` with its own config in a temporary folder: generated host and user keys (ssh-keygen), a
free port, its own ``authorized_keys`` (StrictModes off, no PAM, no passwords; root may log in with a key
only), and ``SetEnv PATH=...`` so that sessions find the project's venv. The client side is an ssh config file
that trusts exactly that host key and uses exactly that user key; tests pass it to imitate through
``IMITATE_SSH_COMMAND="ssh -F <config>"``. Nothing outside the folder is touched, except that a root sshd
needs its privilege-separation folder (/run/sshd), which is created if missing.

If sshd cannot run here, :func:`start_sshd` raises :class:`SshdUnavailableError` with the reason (and sshd's
log); the tests turn that into a failure, never a skip.
"""

from __future__ import annotations

import getpass
import os
import shutil
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest


class SshdUnavailableError(RuntimeError):
    """sshd is missing or would not start; the message says why."""


@dataclass
class SshServer:
    """A running test sshd and the client settings that reach it."""

    root: Path
    port: int
    user: str
    proc: subprocess.Popen[bytes]
    client_config: Path
    user_key: Path
    stranger_key: Path  # a key the server does not accept
    log: Path

    @property
    def url(self) -> str:
        return f"ssh://{self.user}@127.0.0.1:{self.port}"

    def ssh_command(self, stranger: bool = False) -> str:
        """The ``IMITATE_SSH_COMMAND`` for this server (``stranger``: offering only a key it refuses)."""
        cfg = self.client_config.with_name("ssh_config_stranger") if stranger else self.client_config
        return f"ssh -F {cfg}"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _keygen(path: Path) -> None:
    subprocess.run(["ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-C", path.name, "-f", str(path)],
                   check=True,
                   stdout=subprocess.DEVNULL)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _banner(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1) as s:
            return s.recv(64).startswith(b"SSH-")
    except OSError:
        return False


def start_sshd(root: Path, path_dirs: list[str], timeout_s: float = 15.0) -> SshServer:
    """Start sshd in ``root`` (created) with ``path_dirs`` first on the sessions' PATH."""
    sshd = shutil.which("sshd") or ("/usr/sbin/sshd" if Path("/usr/sbin/sshd").exists() else None)
    if sshd is None or shutil.which("ssh") is None or shutil.which("ssh-keygen") is None:
        raise SshdUnavailableError("sshd, ssh or ssh-keygen is missing: install openssh-server and "
                              "openssh-client (`apt-get install -y openssh-server openssh-client`; .ci/run "
                              "does it)")
    root.mkdir(parents=True, exist_ok=True)
    host_key, user_key, stranger = root / "host_ed25519", root / "id_ed25519", root / "stranger_ed25519"
    for k in (host_key, user_key, stranger):
        _keygen(k)
    auth = root / "authorized_keys"
    auth.write_text(user_key.with_suffix(".pub").read_text())
    auth.chmod(0o600)
    user = getpass.getuser()
    if os.geteuid() == 0 and not Path("/run/sshd").is_dir():
        Path("/run/sshd").mkdir(mode=0o755, parents=True)
    port = _free_port()
    path = ":".join([*path_dirs, "/usr/local/bin", "/usr/bin", "/bin"])
    config = root / "sshd_config"
    config.write_text("\n".join([
        f"Port {port}",
        "ListenAddress 127.0.0.1",
        f"HostKey {host_key}",
        f"PidFile {root / 'sshd.pid'}",
        f"AuthorizedKeysFile {auth}",
        "StrictModes no",
        "UsePAM no",
        "PubkeyAuthentication yes",
        "PasswordAuthentication no",
        "KbdInteractiveAuthentication no",
        "PermitRootLogin prohibit-password",
        f"AllowUsers {user}",
        f"SetEnv PATH={path}",
        "X11Forwarding no",
        "PrintMotd no",
        "LogLevel VERBOSE",
        "",
    ]))
    log = root / "sshd.log"
    check = subprocess.run([sshd, "-t", "-f", str(config)], capture_output=True, text=True)
    if check.returncode != 0:
        raise SshdUnavailableError(f"sshd rejects its test config: {check.stderr.strip()}")
    with open(log, "wb") as logf:
        proc = subprocess.Popen([sshd, "-D", "-e", "-f", str(config)], stdout=logf, stderr=logf)
    deadline = time.monotonic() + timeout_s
    while not _banner(port):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise SshdUnavailableError(f"sshd did not start (exit {proc.poll()}): "
                                       f"{log.read_text(errors='replace')[-2000:]}")
        time.sleep(0.1)
    known = root / "known_hosts"
    known.write_text(f"[127.0.0.1]:{port} {host_key.with_suffix('.pub').read_text().split(' ')[0]} "
                     f"{host_key.with_suffix('.pub').read_text().split(' ')[1]}\n")
    client = root / "ssh_config"
    for cfg, key in ((client, user_key), (root / "ssh_config_stranger", stranger)):
        cfg.write_text("\n".join([
            "Host *",
            f"  IdentityFile {key}",
            "  IdentitiesOnly yes",
            "  IdentityAgent none",
            f"  UserKnownHostsFile {known}",
            "  GlobalKnownHostsFile /dev/null",
            "  StrictHostKeyChecking yes",
            "  ConnectTimeout 10",
            "  LogLevel ERROR",
            "",
        ]))
    return SshServer(root=root, port=port, user=user, proc=proc, client_config=client, user_key=user_key,
                     stranger_key=stranger, log=log)


def module_sshd(tmp_path_factory: pytest.TempPathFactory, bin_dir: Path) -> Iterator[SshServer]:
    """The body of a module-scoped ``server`` fixture: an sshd whose sessions find ``bin_dir`` (this venv's
    ``imitate``) on their PATH, stopped after the module; the test fails with the reason when none starts."""
    try:
        srv = start_sshd(tmp_path_factory.mktemp("sshd"), [str(bin_dir)])
    except SshdUnavailableError as e:
        pytest.fail(f"the SSH tests need a local sshd: {e}")
    yield srv
    srv.stop()
