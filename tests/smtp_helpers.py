"""A real SMTP server's side for the e-mail channel tests (aiosmtpd handler and login check)."""

import email
import threading
import time
from email import policy

from aiosmtpd.smtp import AuthResult, LoginPassword

USER, PASSWORD = "shimcast-mail", "pw-for-the-test"


class Inbox:
    """aiosmtpd handler: answers 451 to its first ``fail_first`` messages, then 250.

    ``messages`` holds ``(mail_from, rcpt_tos, parsed message)`` of every accepted one."""

    def __init__(self, fail_first: int = 0):
        self.fail_first = fail_first
        self.tries = 0
        self.messages: list[tuple[str, list[str], email.message.EmailMessage]] = []
        self.lock = threading.Lock()

    async def handle_DATA(self, server, session, envelope):  # noqa: N802 - aiosmtpd's naming
        with self.lock:
            self.tries += 1
            if self.tries <= self.fail_first:
                return "451 4.3.0 mailbox busy, try again later"
            parsed = email.message_from_bytes(envelope.content, policy=policy.default)
            self.messages.append((envelope.mail_from, list(envelope.rcpt_tos), parsed))
        return "250 2.0.0 OK"

    def wait_for(self, predicate, timeout_s: float = 20.0) -> email.message.EmailMessage:
        """The first accepted message ``predicate`` holds for, waiting up to ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                found = [m for _, _, m in self.messages if predicate(m)]
            if found:
                return found[0]
            time.sleep(0.1)
        with self.lock:
            subjects = [m["Subject"] for _, _, m in self.messages]
        raise AssertionError(f"no such e-mail within {timeout_s} s; got {subjects}")


def check_login(server, session, envelope, mechanism, auth_data) -> AuthResult:
    """aiosmtpd authenticator: only USER with PASSWORD logs in."""
    ok = isinstance(auth_data, LoginPassword) and (auth_data.login, auth_data.password) == (
        USER.encode(),
        PASSWORD.encode(),
    )
    return AuthResult(success=ok, handled=False)
