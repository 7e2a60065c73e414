"""Lumped-mass pantograph models."""
from models.pantograph.model import PantographModel, PantographStepper
from models.pantograph.params import PantographParams

__all__ = ["PantographModel", "PantographStepper", "PantographParams"]
