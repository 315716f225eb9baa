"""The MCAP format of pendhil's sessions, independent of how they were recorded.

:mod:`.records` builds MCAP records (messages in bulk with numpy, chunks, the summary);
:mod:`.scan` walks a file record by record (a ``.part`` cut anywhere included);
:mod:`.reader` opens a session (:func:`~pendhil.log.open_session`) and gathers a topic into
numpy; :mod:`.recovery` rewrites a damaged or unfinished file from its intact chunks;
:mod:`.ros2msg` parses the ros2msg schemas stored in a file.
"""
