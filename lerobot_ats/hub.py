"""Resolving a local folder or a Hugging Face Hub repo id to a folder on disk."""

from __future__ import annotations

from pathlib import Path


def resolve_folder(
    path_or_repo_id: str | Path, revision: str | None = None, allow_patterns: list[str] | None = None
) -> Path:
    """A local folder as is; anything else is a Hub repo id, downloaded (and cached) from the Hub."""
    path = Path(path_or_repo_id)
    if path.is_dir():
        return path
    from huggingface_hub import snapshot_download

    return Path(
        snapshot_download(repo_id=str(path_or_repo_id), revision=revision, allow_patterns=allow_patterns)
    )
