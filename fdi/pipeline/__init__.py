"""The whole per-sample diagnosis for a user's loop: the sensor's conversion, the momentum
observer, the PI observer and the accommodation policy in one compiled call
(``fdi.pipeline.diagnoser.Diagnoser``)."""
