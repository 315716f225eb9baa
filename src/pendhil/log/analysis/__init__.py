"""What a session's data means: :mod:`.summary` (the metrics of ``pendhil analyze``) and
:mod:`.rigstatus` (the rig's RigStatus frames decoded into ``/rig/status``)."""
