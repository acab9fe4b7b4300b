"""Where the Level-1 data come from: GFZ's ISDC over HTTPS, PO.DAAC through earthaccess, a local
mirror, or the simulated mission; the download cache with its file identities, retries, and the
extraction of a day's archive members (:mod:`cmoffset.sources.fetch`).

Layer: above :mod:`cmoffset.io` (it names files the way the readers expect them), below everything
that estimates."""
