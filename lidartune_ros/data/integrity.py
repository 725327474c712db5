"""A bag's own integrity checks: MCAP's chunk CRCs (rosbags checks the nonzero ones as it
reads, but writes zeros: :func:`seal_mcap` fills them in) and SQLite's ``quick_check``."""

import sqlite3
import struct
import zlib
from pathlib import Path
from urllib.request import pathname2url

from lidartune_ros.errors import SequenceError

MAGIC = b'\x89MCAP0\r\n'
CHUNK = 0x06
HEAD = struct.Struct('<BQ')  # a record: opcode, body length
CRC_AT = 24  # in a chunk's body: message start and end time, uncompressed size, then the CRC


def seal_mcap(path: Path) -> int:
    """Write the CRC of every uncompressed chunk of ``path`` that has none; returns how many
    (compressed chunks keep theirs: rosbags' writer compresses none by default)."""
    sealed = 0
    with open(path, 'r+b') as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise SequenceError(f'{path}: not an MCAP file')
        while head := f.read(HEAD.size):
            if len(head) < HEAD.size:
                break
            opcode, length = HEAD.unpack(head)
            start = f.tell()
            if opcode == CHUNK:
                body = f.read(length)
                crc, = struct.unpack_from('<I', body, CRC_AT)
                size, = struct.unpack_from('<I', body, CRC_AT + 4)
                compression = body[CRC_AT + 8:CRC_AT + 8 + size]
                records = body[CRC_AT + 8 + size + 8:]
                if crc == 0 and not compression:
                    f.seek(start + CRC_AT)
                    f.write(struct.pack('<I', zlib.crc32(records)))
                    sealed += 1
            f.seek(start + length)
    return sealed


URI_SPECIAL = '%?#'  # rosbags opens SQLite bags by an unquoted file: URI


def check_sqlite(path: Path) -> None:
    """SQLite's ``quick_check`` of every database of bag ``path``: a damaged page is one
    SequenceError naming the file, as is a path rosbags cannot open a SQLite bag under."""
    files = sorted(path.glob('*.db3')) if path.is_dir() else [path]
    for db in (f for f in files if f.suffix == '.db3'):
        sqlite_path_ok(db)
        try:
            with sqlite3.connect(f'file:{pathname2url(str(db))}?mode=ro', uri=True) as conn:
                verdict = conn.execute('PRAGMA quick_check').fetchone()[0]
        except sqlite3.DatabaseError as err:
            verdict = str(err)
        if verdict != 'ok':
            lines = [line.strip(' *') for line in verdict.splitlines()
                     if line.strip(' *') and not line.strip(' *').startswith('in database')]
            more = f' (and {len(lines) - 1} more)' if len(lines) > 1 else ''
            raise SequenceError(f'{db}: damaged bag: SQLite finds {lines[0]}{more}')


def sqlite_path_ok(path: Path) -> None:
    """SequenceError when rosbags could not open a SQLite bag at ``path`` (a ``%``, ``?`` or
    ``#`` in it), saying how to go on."""
    special = sorted({c for c in str(Path(path).resolve()) if c in URI_SPECIAL})
    if special:
        raise SequenceError(f'{path}: a SQLite bag cannot be read or written under a path '
                            f'with {" or ".join(special)} in it (rosbags opens it as a URI): '
                            f'rename the folder, or use MCAP (--storage mcap)')
