# The live link: E-Lumination's Renderer socket, as `elum studio` serves it (docs/studio.md,
# src/studio/link.rs), in Blender. One light document per TCP connection, read to end of
# file (the sender half-closes), answered with one line, `ok: SUMMARY` or `error: CAUSE`;
# `elum analyze --send HOST:PORT [--token T]` is the sender. The studio's limits: 16 MiB per
# document, 5 s without data, 30 s in all, 64 connections at once, and when a token is set a
# first line `token: TOKEN`, checked before the rest is read.
#
# The socket runs on background threads that never touch bpy: an accepted document is kept
# here, under a lock, and the main thread picks it up (a bpy.app.timers callback in the UI,
# or the APPLY operator directly). Nothing is applied until APPLY.

import hmac
import json
import socket
import threading
import time
import xml.etree.ElementTree as ET

MIB = 1024 * 1024
MAX_DOCUMENT = 16 * MIB
IDLE_TIMEOUT = 5.0
TOTAL_TIMEOUT = 30.0
MAX_CONNECTIONS = 64
MAX_TOKEN_LINE = 1024
UNAUTHORISED = ("unauthorised (the first line must be `token: TOKEN`: "
                "elum analyze --send ADDR --token TOKEN)")
LOOPBACK = {"127.0.0.1", "::1", "localhost"}
TOKEN_CHARS = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-._~")


class Refused(Exception):
    pass


class Arrival:
    def __init__(self, seq, data, kind, summary, peer):
        self.seq = seq
        self.data = data
        self.kind = kind          # "xml" or "json"
        self.summary = summary
        self.peer = peer
        self.when = time.time()


def check_token(token):
    """None when the token is acceptable (as `elum studio --token` checks it), else why."""
    if not 1 <= len(token) <= 256 or not set(token) <= TOKEN_CHARS:
        return "the live-link token must be 1-256 of A-Z a-z 0-9 - . _ ~"
    return None


def token_of(line):
    if line.endswith(b"\r"):
        line = line[:-1]
    if not line.startswith(b"token:"):
        return None
    try:
        return line[len(b"token:"):].decode("utf-8").strip()
    except UnicodeDecodeError:
        return None


def without_token_line(doc):
    nl = doc.find(b"\n")
    if nl >= 0 and token_of(doc[:nl]) is not None:
        return doc[nl + 1:]
    if nl < 0 and token_of(doc) is not None:
        return b""
    return doc


def _setup_text(kind, ratio):
    if kind == "ThreePoint":
        try:
            return f"three-point {float(ratio):.2f}:1"
        except (TypeError, ValueError):
            return "three-point"
    if kind == "CrossKeys":
        return "cross keys"
    return str(kind)


def read_document(doc):
    """(kind, summary) of a light document, as the studio summarises it ("1 analysis,
    first: theta 142.6, three-point 2.23:1"); raises Refused with the cause. A structural
    check: elum's own reader reads it again on APPLY."""
    if doc.lstrip(b"\xef\xbb\xbf \t\r\n")[:1] not in (b"<", b"{"):
        raise Refused("is neither light XML (which starts with '<') nor light JSON "
                      "(which starts with '{')")
    try:
        text = doc.decode("utf-8")
    except UnicodeDecodeError as e:
        raise Refused(f"is not UTF-8 text (byte {e.start})") from None
    body = text.lstrip("\ufeff \t\r\n")
    if body.startswith("<"):
        if "<!DOCTYPE" in body or "<!ENTITY" in body:
            raise Refused("a light document has no DOCTYPE or entities")
        try:
            root = ET.fromstring(body)
        except ET.ParseError as e:
            raise Refused(f"line {e.position[0]}: {e.msg if hasattr(e, 'msg') else e}") from None
        if root.tag != "Lighting":
            raise Refused(f"the root element is <{root.tag}>, not <Lighting>")
        analyses = root.findall("Analysis")
        cuts = root.findall("Cut")
        if not analyses:
            raise Refused("the document holds no <Analysis>")
        first = analyses[0]
        d = first.find("Direction")
        s = first.find("Setup")
        theta = d.get("theta") if d is not None else None
        setup = _setup_text(s.get("type"), s.get("keyFillRatio")) if s is not None else "?"
        kind = "xml"
    elif body.startswith("{"):
        try:
            root = json.loads(body)
        except ValueError as e:
            raise Refused(f"JSON: {e}") from None
        analyses = root.get("analyses") if isinstance(root, dict) else None
        if not isinstance(analyses, list) or not analyses:
            raise Refused("the document holds no analyses")
        cuts = root.get("cuts") or []
        first = analyses[0] if isinstance(analyses[0], dict) else {}
        theta = (first.get("direction") or {}).get("theta")
        s = first.get("setup") or {}
        setup = _setup_text(s.get("type"), s.get("keyFillRatio"))
        kind = "json"
    else:
        raise Refused("is neither light XML (which starts with '<') nor light JSON "
                      "(which starts with '{')")
    n = len(analyses)
    try:
        theta_text = f"{float(theta):.1f}"
    except (TypeError, ValueError):
        theta_text = "?"
    summary = f"{n} {'analysis' if n == 1 else 'analyses'}"
    if cuts:
        summary += f", {len(cuts)} cuts"
    summary += f", first: theta {theta_text}, {setup}"
    return kind, summary


class LiveLink:
    def __init__(self, host, port, token=None, max_document=MAX_DOCUMENT,
                 idle_timeout=IDLE_TIMEOUT, total_timeout=TOTAL_TIMEOUT,
                 max_connections=MAX_CONNECTIONS, log=None):
        self.host = host
        self.port = port
        self.token = token or None
        self.max_document = max_document
        self.idle_timeout = idle_timeout
        self.total_timeout = total_timeout
        self.slots = threading.BoundedSemaphore(max_connections)
        self.log = log or (lambda line: print(f"elumination: warning: live link: {line}", flush=True))
        self._lock = threading.Lock()
        self._latest = None
        self._seq = 0
        self._stop = threading.Event()
        self._sock = None
        self._thread = None
        self.address = None

    def start(self):
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        self._sock = socket.create_server((self.host, self.port), family=family)
        self._sock.settimeout(0.2)
        self.address = self._sock.getsockname()[:2]
        self._thread = threading.Thread(target=self._serve, name="elumination-live-link",
                                        daemon=True)
        self._thread.start()

    def stop(self):
        self._stop.set()
        if self._sock is not None:
            try:
                self._sock.close()
            except OSError:
                pass
        if self._thread is not None:
            self._thread.join(2.0)

    @property
    def running(self):
        return self._thread is not None and self._thread.is_alive() and not self._stop.is_set()

    def latest(self):
        with self._lock:
            return self._latest

    def _serve(self):
        while not self._stop.is_set():
            try:
                conn, peer = self._sock.accept()
            except socket.timeout:
                continue
            except OSError:
                if self._stop.is_set():
                    break
                time.sleep(0.005)
                continue
            if not self.slots.acquire(blocking=False):
                self._answer(conn, "error: too many connections, try again")
                self.log(f"{peer[0]}:{peer[1]}: refused, too many connections")
                continue
            threading.Thread(target=self._handle, args=(conn, peer), daemon=True).start()

    def _answer(self, conn, line):
        try:
            conn.settimeout(self.idle_timeout)
            conn.sendall((line + "\n").encode("utf-8"))
            conn.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        finally:
            conn.close()

    def _handle(self, conn, peer):
        who = f"{peer[0]}:{peer[1]}"
        try:
            try:
                data = self._read(conn)
                if not data:
                    raise Refused("empty document")
                kind, summary = read_document(data)
            except Refused as e:
                self.log(f"{who}: {e}")
                self._answer(conn, f"error: {e}")
                return
            with self._lock:
                self._seq += 1
                self._latest = Arrival(self._seq, data, kind, summary, who)
            self._answer(conn, f"ok: {summary}")
        finally:
            self.slots.release()

    def _check(self, line):
        got = token_of(line)
        if got is None or not hmac.compare_digest(got.encode(), self.token.encode()):
            raise Refused(UNAUTHORISED)

    def _read(self, conn):
        deadline = time.monotonic() + self.total_timeout
        doc = bytearray()
        verified = self.token is None
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise Refused(f"the document did not arrive within {self.total_timeout:g} s")
            conn.settimeout(min(self.idle_timeout, left))
            try:
                chunk = conn.recv(64 * 1024)
            except socket.timeout:
                if time.monotonic() >= deadline:
                    raise Refused(f"the document did not arrive within {self.total_timeout:g} s") from None
                raise Refused(f"no data for {self.idle_timeout:g} s (end the document by "
                              "closing the connection's write side)") from None
            except OSError as e:
                raise Refused(f"cannot read: {e.strerror or e}") from None
            if not chunk:
                break
            if len(doc) + len(chunk) > self.max_document:
                raise Refused(f"the document is larger than {self.max_document // MIB} MiB")
            doc += chunk
            if not verified:
                nl = doc.find(b"\n")
                if nl >= 0:
                    self._check(bytes(doc[:nl]))
                    verified = True
                elif len(doc) > MAX_TOKEN_LINE:
                    self._check(b"")
        if not verified:
            self._check(bytes(doc))
        return without_token_line(bytes(doc))


# The one link of this Blender session, and what the main thread has seen of it.
link = None
seen = 0


def start(host, port, token):
    global link, seen
    if link is not None and link.running:
        return link
    if token:
        why = check_token(token)
        if why:
            raise ValueError(why)
    elif host not in LOOPBACK:
        raise ValueError(f"the live link on {host} is reachable from other machines: set a "
                         "token in the add-on preferences (live_token), or listen on 127.0.0.1")
    link = LiveLink(host, port, token)
    link.start()
    seen = 0
    return link


def stop():
    global link
    if link is not None:
        link.stop()
    link = None


def pending():
    """The newest document that arrived and was not applied yet, or None."""
    if link is None:
        return None
    a = link.latest()
    if a is None or a.seq <= seen:
        return None
    return a


def mark_applied(arrival):
    global seen
    seen = max(seen, arrival.seq)
