"""Recording a session: the path from the control thread to the ``.mcap`` on disk.

:mod:`.recorder` (the :class:`~pendhil.log.Recorder` API) packs each record into the
shared-memory ring (:mod:`.ring`); a writer (:mod:`.host`: a process started as
:mod:`.writer_process`, or a thread; :mod:`.inline`: the recording thread itself, for a
co-simulation) takes the slots (:mod:`.consumer`), splits them into topic payloads
(:mod:`.batch`; a co-simulation's bulk tick rows become message records in place,
:mod:`.tickblock`), and writes chunks (:mod:`.writer` on :mod:`.chunkfile`, :mod:`.drain`) in
the MCAP format of :mod:`pendhil.log.mcap`. :mod:`.methods` declares the typed recording
methods. :mod:`.sigterm` makes SIGTERM end a recording like
Ctrl-C; :mod:`.livelock` locks the ``.part`` being written; :mod:`.metadata` and
:mod:`.events` build the records the caller passes as dicts and text; :mod:`.steps` stores
piecewise-constant topics as their steps; :mod:`.config` holds the writer's options.
"""
