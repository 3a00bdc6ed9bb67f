"""Independent check of an aerosph result file with the Python `mcap` reader.

Prints one JSON line: topics with message counts, schema names, metadata
record names, and whether the summary/indexes were present. Exits non-zero
if the file cannot be read.
"""
import json
import sys

from mcap.reader import make_reader


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = {}
        schemas = {}
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if schema is not None:
                schemas[channel.topic] = schema.name
        metadata = [m.name for m in reader.iter_metadata()]
    print(json.dumps({
        "topics": counts,
        "schemas": schemas,
        "metadata": metadata,
        "has_summary": summary is not None,
        "chunk_indexes": len(summary.chunk_indexes) if summary else 0,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
