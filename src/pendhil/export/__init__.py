"""pendhil's controller and system as FMI/SSP artefacts for other co-simulation masters:
the designed ``StatePIController.fmu`` (:mod:`.controller`), the pendulum system as an
SSP archive (:mod:`.ssp`), and a Python driver of the controller FMU (:mod:`.fmu_block`)."""
