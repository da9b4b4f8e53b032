"""Who may reach the UI: ``cyclebench ui`` refuses a non-loopback ``--host`` without
``--allow-remote`` and says why with it; the reverse proxy of docs/deploy.md passes ``nginx -t``
and, served on a loopback port in front of a stand-in upstream, refuses requests without
credentials and passes those with them."""

from __future__ import annotations

import base64
import http.server
import os
import re
import shutil
import socket
import subprocess
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from cyclebench.cli import check_ui_host, main

REPO = Path(__file__).resolve().parents[2]
NGINX = shutil.which("nginx") or next(
    (p for p in ("/usr/sbin/nginx", "/sbin/nginx") if Path(p).exists()), None
)
OPENSSL = shutil.which("openssl")


def test_ui_refuses_a_remote_host_without_allow_remote(capsys) -> None:
    assert main(["ui", "--host", "0.0.0.0", "--warehouse", "/nonexistent"]) == 2
    err = capsys.readouterr().err
    assert "--allow-remote" in err and "no login" in err and "docs/deploy.md" in err
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        check_ui_host(host, allow_remote=False)  # the loopback needs nothing
    check_ui_host("0.0.0.0", allow_remote=True)
    out = capsys.readouterr().out
    assert "anyone who reaches this port can launch, wipe or re-run" in out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _deploy_nginx_block() -> str:
    text = (REPO / "docs" / "deploy.md").read_text()
    (block,) = re.findall(r"```nginx\n(.*?)```", text, flags=re.S)
    return block


@pytest.mark.skipif(
    NGINX is None or OPENSSL is None,
    reason="nginx (Debian package nginx; .ci/run installs it) or openssl is not installed",
)
def test_the_documented_reverse_proxy_asks_for_credentials(tmp_path: Path) -> None:
    block = _deploy_nginx_block()
    # the documented block as a lab would install it, with this test's files and ports
    cert, key, users = tmp_path / "cert.pem", tmp_path / "key.pem", tmp_path / "htpasswd"
    subprocess.run(
        [OPENSSL, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj",
         "/CN=127.0.0.1", "-keyout", str(key), "-out", str(cert)],
        check=True, capture_output=True, timeout=60,
    )  # fmt: skip
    hashed = subprocess.run(
        [OPENSSL, "passwd", "-apr1", "s3cret"], check=True, capture_output=True, text=True
    ).stdout.strip()
    users.write_text(f"lab:{hashed}\n")
    upstream_port, proxy_port = _free_port(), _free_port()
    conf = (
        block.replace("/etc/ssl/certs/cyclebench.pem", str(cert))
        .replace("/etc/ssl/private/cyclebench.key", str(key))
        .replace("/etc/nginx/cyclebench.htpasswd", str(users))
        .replace("127.0.0.1:3000", f"127.0.0.1:{upstream_port}")
        .replace("listen 443 ssl;", f"listen 127.0.0.1:{proxy_port} ssl;")
    )
    assert conf.count(str(tmp_path)) == 3 and f"127.0.0.1:{upstream_port}" in conf
    main_conf = tmp_path / "nginx.conf"
    temp = tmp_path / "temp"
    temp.mkdir()
    # run as root (CI), nginx's workers would drop to nobody, who cannot read pytest's tmp folder
    worker = "user root;\n" if os.geteuid() == 0 else ""
    main_conf.write_text(
        f"{worker}pid {tmp_path}/nginx.pid;\nerror_log {tmp_path}/error.log;\nevents {{}}\n"
        f"http {{\n  access_log off;\n  client_body_temp_path {temp}/body;\n"
        f"  proxy_temp_path {temp}/proxy;\n  fastcgi_temp_path {temp}/fastcgi;\n"
        f"  uwsgi_temp_path {temp}/uwsgi;\n  scgi_temp_path {temp}/scgi;\n{conf}\n}}\n"
    )
    check = subprocess.run(
        [NGINX, "-t", "-c", str(main_conf), "-p", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert check.returncode == 0, check.stderr
    assert "syntax is ok" in check.stderr and "test is successful" in check.stderr

    class Upstream(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = b"dagster ui stand-in"
            self.send_response(200)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", upstream_port), Upstream)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    proxy = subprocess.Popen(
        [NGINX, "-c", str(main_conf), "-p", str(tmp_path), "-g", "daemon off;"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        import ssl

        insecure = ssl.create_default_context()
        insecure.check_hostname = False
        insecure.verify_mode = ssl.CERT_NONE
        url = f"https://127.0.0.1:{proxy_port}/"

        def get(auth: str | None) -> tuple[int, bytes]:
            req = urllib.request.Request(url)
            if auth is not None:
                req.add_header("Authorization", "Basic " + base64.b64encode(auth.encode()).decode())
            try:
                with urllib.request.urlopen(req, context=insecure, timeout=5) as response:
                    return response.status, response.read()
            except urllib.error.HTTPError as exc:
                return exc.code, b""

        deadline = time.monotonic() + 20
        while True:
            try:
                status, _ = get(None)
                break
            except OSError:
                if time.monotonic() > deadline or proxy.poll() is not None:
                    raise
                time.sleep(0.1)
        assert status == 401
        assert get("lab:wrong")[0] == 401
        assert get("lab:s3cret") == (200, b"dagster ui stand-in")
    finally:
        proxy.terminate()
        proxy.wait(timeout=10)
        server.shutdown()
        server.server_close()
