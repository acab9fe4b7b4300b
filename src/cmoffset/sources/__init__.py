"""Where the Level-1 data come from, the raw-archive cache and the extraction of the members an event needs.

Sources (``config.yaml: source``, docs/formats.md):

``isdc``
    GFZ ISDC over anonymous HTTPS, ``fetch.isdc_url`` (https://isdc-data.gfz.de/grace-fo) plus
    ``Level-1A/JPL/INSTRUMENT/RL04/YYYY/gracefo_1A_YYYY-MM-DD_RL04.ascii.noLRI.tgz`` (and the
    same for ``1B``). Archives are cached under ``<data_root>/raw/`` in the same tree.
``podaac``
    PO.DAAC granules of ``fetch.podaac_short_names`` (Earthdata login) through the optional
    package ``earthaccess`` (``pip install earthaccess`` or ``pip install -e .[podaac]``),
    imported only when this source is used. Cached in the same ``<data_root>/raw/`` tree.
``local``
    An existing mirror of the archive tree at ``local_root``; archives are read in place.
``synthetic``
    Exactly the ``local`` code path with the root ``<data_root>/synthetic`` (written by
    ``cmoffset.simulate.generate_mission``).

The download path (``download_to_cache``) streams to a unique ``*.part`` file beside the
target, checks the byte count against Content-Length, verifies the content (a gzip stream
whose CRC holds and a tar archive that reads to its end), and only then moves the file into
place with ``os.replace``. 5xx answers, connection errors, timeouts, truncated transfers and
corrupt archives are retried with exponential backoff (``fetch.retries``, ``fetch.backoff_s``);
a 404 is final and means "no data for that day". Nothing half-written stays in the cache,
not even after the last attempt. When the host cannot be reached at all (DNS failure,
connection refused or connect timeout on every attempt) one ``OfflineError`` says so and
offers the offline alternatives.

Missing data is not an error of the workflow: ``extract_event_inputs`` reports the days it
could not serve in ``missing_days`` and the caller (``python -m cmoffset.steps.cli fetch-event``,
which writes the event's ``inputs.json``) marks the event as lacking data.

Where the SOE file (TN-01_SOE.txt) lives (``soe: auto``):

* ``local`` / ``synthetic``: ``<root>/TN-01_SOE.txt``.
* ``isdc``: ``<isdc_url>/DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt`` (``fetch.soe_isdc_relpath``).
  ISDC publishes the GRACE-FO technical notes in ``grace-fo/DOCUMENTS/TECHNICAL_NOTES/`` on
  ``https://isdc-data.gfz.de/`` (the directory that public sync tools list for TN-13/TN-14);
  TN-01_SOE.txt is the file name the SOE carries in the Level-1 documentation and in GROOPS.
* ``podaac``: the PO.DAAC documentation bucket,
  ``https://archive.podaac.earthdata.nasa.gov/podaac-ops-cumulus-docs/gracefo/open/docs/TN-01_SOE.txt``
  (``fetch.soe_podaac_url``; the bucket that serves the GRACE-FO technical notes), falling
  back on the ISDC copy when that fails.

The spacecraft-events log TN-01a_SCE.txt (``sce: auto``), published beside the SOE and the only
place where GRACE-FO's CoM calibration campaigns and the CoM change of each trim are written,
lives in the same places under its own name (``fetch.sce_isdc_relpath``, ``fetch.sce_podaac_url``).

A cached document is reused; pass ``refresh=True`` to fetch the newest one.

The command line of these steps is :mod:`cmoffset.steps.cli` (``fetch-soe``, ``fetch-sce``, ``fetch-event``).

The modules, from the bottom:

* :mod:`~cmoffset.sources.settings`: the ``fetch:`` section, the source, its roots, its identity;
* :mod:`~cmoffset.sources.locations`: the products of an archive, its URL, cache and tree paths;
* :mod:`~cmoffset.sources.verify`: a complete .tgz, a text document (``CorruptFileError``);
* :mod:`~cmoffset.sources.cache`: the recorded identity (size, sha256) of every cached file;
* :mod:`~cmoffset.sources.http`: the atomic, verified, retried download (``download_to_cache``);
* :mod:`~cmoffset.sources.podaac`: PO.DAAC granules through ``earthaccess``;
* :mod:`~cmoffset.sources.archives`: one daily archive (``ensure_archive``), many (``fetch_archives``);
* :mod:`~cmoffset.sources.extract`: the named members of one archive (``extract_members_needed``);
* :mod:`~cmoffset.sources.event_inputs`: an event's days (``extract_event_inputs``);
* :mod:`~cmoffset.sources.documents`: the SOE and the SCE (``fetch_document``).

The callers' API is re-exported here (``__all__``): ``from cmoffset import sources`` and
``sources.extract_event_inputs(...)``. Monkeypatch a name in the module that holds it.

Layer: on :mod:`cmoffset.io` (it names files the way the readers expect them) and the base
modules; only the workflow imports it, nothing that estimates does.
"""

from cmoffset.sources.archives import ensure_archive, fetch_archives
from cmoffset.sources.cache import check_identity, identity_path, record_identity, recorded_identity
from cmoffset.sources.documents import (
    document_urls,
    fetch_document,
    fetch_sce,
    fetch_soe,
    soe_cache_path,
    soe_urls,
)
from cmoffset.sources.event_inputs import extract_event_inputs, extract_event_inputs_detailed
from cmoffset.sources.extract import extract_members_needed, member_reusable
from cmoffset.sources.http import OFFLINE_HINT, download_to_cache, make_session
from cmoffset.sources.locations import (
    DOCUMENTS,
    LEVELS,
    PRODUCTS,
    SCE_NAME,
    SOE_NAME,
    cache_path_for,
    local_path_for,
    member_names,
    url_for,
)
from cmoffset.sources.podaac import download_podaac, import_earthaccess, podaac_login
from cmoffset.sources.settings import (
    SOURCES,
    data_root,
    fetch_settings,
    level1_dir,
    source_identity,
    source_of,
    source_root,
)
from cmoffset.sources.verify import CorruptFileError, verify_archive, verify_text

__all__ = [
    # settings
    "SOURCES", "fetch_settings", "source_of", "data_root", "source_root", "source_identity", "level1_dir",
    # locations
    "PRODUCTS", "LEVELS", "SOE_NAME", "SCE_NAME", "DOCUMENTS",
    "url_for", "cache_path_for", "local_path_for", "member_names",
    # verify
    "CorruptFileError", "verify_archive", "verify_text",
    # cache
    "identity_path", "record_identity", "recorded_identity", "check_identity",
    # http
    "OFFLINE_HINT", "make_session", "download_to_cache",
    # podaac
    "import_earthaccess", "podaac_login", "download_podaac",
    # archives
    "ensure_archive", "fetch_archives",
    # extract
    "member_reusable", "extract_members_needed",
    # event_inputs
    "extract_event_inputs", "extract_event_inputs_detailed",
    # documents
    "document_urls", "soe_urls", "soe_cache_path", "fetch_soe", "fetch_sce", "fetch_document",
]
