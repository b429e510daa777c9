"""The model's equations: the assembled modal system, its equations of motion and the
linearised modes."""
