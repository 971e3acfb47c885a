"""An independent reader of a Chrome trace-event JSON file (the format Perfetto and
chrome://tracing open), written from the format's documentation with the standard
library only: the Perfetto trace processor would download a binary at run time,
which a hermetic test cannot do.

Checks what a viewer relies on (every event has a phase, a name, a pid, a tid; a
complete event has a non-negative duration; timestamps are numbers; metadata names
every thread used) and prints one JSON object: complete events per thread name and
category, instant events per thread name, and the names of the processes.
Exits 2 on a file that breaks the format.
"""
import json
import sys


def fail(why):
    print(json.dumps({"error": why}))
    sys.exit(2)


def main(path):
    with open(path) as f:
        doc = json.load(f)
    events = doc["traceEvents"] if isinstance(doc, dict) else doc
    threads, processes = {}, {}
    for e in events:
        if e.get("ph") == "M":
            if e.get("name") == "thread_name":
                threads[(e["pid"], e["tid"])] = e["args"]["name"]
            elif e.get("name") == "process_name":
                processes[e["pid"]] = e["args"]["name"]
    spans, instants = {}, {}
    for i, e in enumerate(events):
        ph = e.get("ph")
        if ph is None or "name" not in e or "pid" not in e:
            fail(f"event {i} lacks ph/name/pid")
        if ph == "M":
            continue
        if not isinstance(e.get("ts"), (int, float)):
            fail(f"event {i} has no numeric ts")
        key = (e["pid"], e.get("tid"))
        if key not in threads:
            fail(f"event {i} is on a thread without a name: {key}")
        thread = threads[key]
        if ph == "X":
            if not isinstance(e.get("dur"), (int, float)) or e["dur"] < 0:
                fail(f"complete event {i} has a bad duration")
            by = spans.setdefault(thread, {})
            by[e.get("cat", "")] = by.get(e.get("cat", ""), 0) + 1
        elif ph == "i":
            instants[thread] = instants.get(thread, 0) + 1
        else:
            fail(f"event {i} has an unexpected phase {ph!r}")
    print(json.dumps({"spans": spans, "instants": instants, "processes": sorted(processes.values())}))


if __name__ == "__main__":
    main(sys.argv[1])
