"""A thin fmpy FMU2Slave session that records every log line, for FMI behaviour tests."""

from __future__ import annotations

from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE


class FMU2LoggedSlave(FMU2Slave):
    """FMU2Slave (fmpy binds functions by the "FMU2" class-name prefix) with a logger that keeps (status, category, message) tuples in ``self.log``."""

    def __init__(self, unzipdir: str, name: str = "trms") -> None:
        md = read_model_description(unzipdir)
        super().__init__(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="trms", instanceName=name)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log: list[tuple[int, str, str]] = []

        def logger(env, instance, status, category, message) -> None:
            self.log.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks_struct = fmi2CallbackFunctions()
        self.callbacks_struct.logger = self._logger
        self.callbacks_struct.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks_struct.freeMemory = defaultCallbacks.freeMemory

    def start(self, start_values: dict[str, float] | None = None, logging_on: bool = False) -> "FMU2LoggedSlave":
        self.instantiate(callbacks=self.callbacks_struct, loggingOn=logging_on)
        self.setupExperiment(startTime=0.0)
        self.enterInitializationMode()
        for name, value in (start_values or {}).items():
            self.setReal([self.vr[name]], [float(value)])
        self.exitInitializationMode()
        return self

    def real(self, *names: str) -> list[float]:
        return self.getReal([self.vr[n] for n in names])

    def set_inputs(self, u_m: float, u_t: float) -> None:
        self.setReal([self.vr["u_m"], self.vr["u_t"]], [u_m, u_t])

    def messages(self) -> str:
        return "\n".join(m for _, _, m in self.log)


def unzip(fmu: Path, target: Path) -> str:
    return extract(str(fmu), str(target))
