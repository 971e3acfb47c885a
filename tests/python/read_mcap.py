"""An independent reader of manyhands MCAP files: foxglove's Python `mcap` package.

Prints one JSON object: message counts per topic, schema names and encodings per
topic, metadata record names, attachment names. Exits 2 on a file it cannot read.
"""
import json
import sys

from mcap.reader import make_reader


def main(path):
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            counts = {}
            schemas = {}
            for schema, channel, _message in reader.iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                schemas[channel.topic] = {
                    "schema": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                    "message_encoding": channel.message_encoding,
                }
            stats = {}
            if summary is not None and summary.statistics is not None:
                for cid, n in summary.statistics.channel_message_counts.items():
                    stats[summary.channels[cid].topic] = n
            metadata = [m.name for m in reader.iter_metadata()]
            attachments = [a.name for a in reader.iter_attachments()]
    except Exception as e:  # any failure of the reader is the answer
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}))
        return 2
    print(json.dumps({"counts": counts, "statistics": stats, "schemas": schemas,
                      "metadata": metadata, "attachments": attachments}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
