"""Every file the protocol schema generates, by path: the C++ codec, the vectors, protocol.md."""
from __future__ import annotations

from pathlib import Path

from .catalog import SCHEMA
from .emit_cpp import emit_protocol_cpp

from ...paths import SOURCE_ROOT as ROOT


def protocol_files(root: Path = ROOT) -> dict[Path, str]:
    """Path -> content. The vectors and protocol.md go through the Python codec, which is
    itself interpreted from the schema, so both codecs meet in the same file."""
    from virhc.host import protocol_vectors  # imports the codec built from SCHEMA

    files = {root / rel: text for rel, text in emit_protocol_cpp(SCHEMA).items()}
    files[protocol_vectors.VECTORS_PATH] = protocol_vectors.render_vectors()
    files[protocol_vectors.SPEC_PATH] = protocol_vectors.render_spec(protocol_vectors.SPEC_PATH.read_text())
    return files
