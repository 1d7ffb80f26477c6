"""The folders coopgvf writes into: plain names, checked paths, a lock, a manifest, commits.

A command that writes into a folder (a run's or a sweep's ``--out``) holds an exclusive
:func:`fcntl.flock` on the folder itself (released by the kernel when the process ends,
however it ends; no lock file is left), and a second command is refused. A folder coopgvf
manages holds, besides the results:

``.coopgvf-manifest.json``
    What coopgvf wrote there: every file with its size and SHA-256, the run id. It is the
    only proof coopgvf accepts that a file is its own: ``--force`` replaces or removes a file
    only if the manifest lists it with the same contents.
``.coopgvf-stage-<id>/``
    The files of a run being written. Nothing in the folder changes while a run computes and
    writes; a folder left by a killed command is removed by the next one.
``.coopgvf-commit-<id>/``
    The same folder once complete: renaming the stage to this name (one atomic step) commits
    the run. The files are then moved into place and the manifest last; a command killed in
    between leaves this folder, and the next command that writes there finishes the moves
    (once it has checked the commit is coopgvf's own); readers read the new run through it and
    change nothing. So the folder is always exactly the previous run or exactly the new one.

Every name a manifest or commit lists is confined (``NAME`` or ``figures/NAME``), and every
file below the folder is opened, replaced or removed without following a link (:mod:`.safe`);
a manifest or commit that breaks a rule makes the folder foreign, and nothing is touched.

Examples
--------
>>> check_name("paper-2d")
'paper-2d'
>>> check_name("../x")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
coopgvf.base.output_folder.names.OutputError: name: must be a plain file name (...), got '../x'
>>> import tempfile
>>> with tempfile.TemporaryDirectory() as tmp:
...     with FolderLock(tmp):
...         commit = Commit(tmp)
...         _ = commit.path("a.txt").write_text("new")
...         written = commit.commit()
...     sorted(read_manifest(tmp).files), [p.name for p in written]
(['a.txt'], ['a.txt'])
"""

# The sub-modules, one concept each; everything public is re-exported here, and
# ``coopgvf.base.output_folder`` stays the one import path of the commands:
#   names     OutputError, check_name, check_output_path, check_member (a listed name's rules)
#             and the names of coopgvf's own files
#   safe      files below a folder opened, replaced and removed without following a link
#   lock      FolderLock, busy, release and release_all
#   manifest  Manifest (checked whole when read), read_manifest, file_digest, verify,
#             check_replaceable
#   commit    Commit (stage, commit, roll forward), pending_commit (is it coopgvf's?), recover
#   claim     claim_folder (a writer's folder), write_managed (one file, any writer) and
#             check_target (its refusals, checked before anything is computed)
#   settle    settle (a reader's folder: read as it is, never written)

from __future__ import annotations

from coopgvf.base.output_folder.claim import check_target, claim_folder, write_managed
from coopgvf.base.output_folder.commit import Commit, pending_commit, recover
from coopgvf.base.output_folder.lock import FolderLock, busy, release, release_all
from coopgvf.base.output_folder.manifest import (
    Manifest,
    check_replaceable,
    file_digest,
    is_managed,
    read_manifest,
    verify,
)
from coopgvf.base.output_folder.names import (
    MANIFEST_NAME,
    OutputError,
    check_member,
    check_name,
    check_output_path,
    default_output,
)
from coopgvf.base.output_folder.settle import settle

__all__ = [
    "MANIFEST_NAME",
    "Commit",
    "FolderLock",
    "Manifest",
    "OutputError",
    "busy",
    "check_member",
    "check_name",
    "check_output_path",
    "check_replaceable",
    "check_target",
    "claim_folder",
    "default_output",
    "file_digest",
    "is_managed",
    "pending_commit",
    "read_manifest",
    "recover",
    "release",
    "release_all",
    "settle",
    "verify",
    "write_managed",
]
