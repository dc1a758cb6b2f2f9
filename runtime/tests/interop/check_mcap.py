"""Reads an MCAP file with the Python `mcap` package, an MCAP reader independent of ours, and
prints what it found as one JSON object. Used by runtime/tests/recorder.rs.

Usage: check_mcap.py FILE

Two readers, both checking every CRC: `make_reader` (on a file, the SeekingReader, which starts
at the footer: it uses the summary's chunk indexes when the file has them and reads front to back
when the footer says there is no summary) and the NonSeekingReader, which reads front to back and
checks the data section CRC in the data end record. Any error (no footer, a bad CRC, a record cut
off) ends the script with a traceback and a non-zero exit.
"""

import collections
import json
import sys

from mcap.reader import NonSeekingReader, make_reader


def messages(reader):
    return [
        (channel.topic, message.sequence, message.log_time)
        for _schema, channel, message in reader.iter_messages()
    ]


def main(path):
    with open(path, "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        indexed = messages(reader)
        metadata = [record.name for record in reader.iter_metadata()]
    with open(path, "rb") as stream:
        linear = messages(NonSeekingReader(stream, validate_crcs=True))
    statistics = summary.statistics if summary is not None else None
    print(
        json.dumps(
            {
                "reader": type(reader).__name__,
                "messages": len(indexed),
                "linear_messages": len(linear),
                "readers_agree": indexed == linear,
                "summary": summary is not None,
                "chunk_indexes": len(summary.chunk_indexes) if summary is not None else 0,
                "statistics_messages": statistics.message_count if statistics else None,
                "metadata": metadata,
                "topics": dict(collections.Counter(topic for topic, _, _ in indexed)),
                "last_log_time": indexed[-1][2] if indexed else None,
            }
        )
    )


if __name__ == "__main__":
    main(sys.argv[1])
