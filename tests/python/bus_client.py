"""An independent zenoh client (eclipse-zenoh) that does what a test plan says, one
step at a time, and prints one JSON line per step: open a session (plain, TLS
without a certificate, or mutual TLS as one identity of a pki directory), put
bytes on a key, declare a liveliness token, query a key, wait until stdin closes.

Usage: bus_client.py PLAN_JSON
PLAN_JSON: a list of steps, e.g.
  [{"open": {"endpoint": "tls/127.0.0.1:7447", "pki": "run/pki", "name": "operator",
             "timeout_ms": 3000}},
   {"get": "mh/F/status"}, {"put": {"key": "mh/F/decision", "hex": "4d48"}},
   {"put": {"key": "mh/F/report/R", "hex": "4d4852", "pad_to": 100000, "pad": 7}}]
"""
import json
import sys
import time

import zenoh

from fleetbus import config


def out(obj):
    print(json.dumps(obj), flush=True)


def main() -> int:
    plan = json.loads(sys.argv[1])
    session = None
    tokens = []
    for step in plan:
        (verb, arg), = step.items()
        if verb == "open":
            try:
                session = zenoh.open(config(arg["endpoint"], arg.get("pki"), arg.get("name"), arg.get("ca"), arg.get("timeout_ms", 3000)))
                out({"open": True})
            except Exception as e:  # zenoh.ZError, and anything the TLS layer raises
                out({"open": False, "error": str(e)})
                return 0
        elif verb == "put":
            payload = bytes.fromhex(arg["hex"])
            # "pad_to": N pads the payload with byte "pad" to N bytes (a long message
            # without a long command line).
            if "pad_to" in arg:
                payload += bytes([arg.get("pad", 0)]) * (arg["pad_to"] - len(payload))
            session.put(arg["key"], payload)
            out({"put": arg["key"]})
        elif verb == "token":
            tokens.append(session.liveliness().declare_token(arg))
            out({"token": arg})
        elif verb == "get":
            replies = []
            for reply in session.get(arg, timeout=3.0):
                if reply.ok is not None:
                    replies.append(reply.ok.payload.to_string())
            out({"get": arg, "replies": replies})
        elif verb == "flush":
            # A query to a key nobody answers returns once the router has seen every
            # message this session sent before it: the puts above have been routed.
            list(session.get(arg, timeout=1.0))
            out({"flushed": True})
        elif verb == "wait_stdin":
            sys.stdin.read()
            out({"stdin": "closed"})
        else:
            out({"error": f"unknown step {verb}"})
            return 2
    if session is not None:
        for t in tokens:
            t.undeclare()
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
