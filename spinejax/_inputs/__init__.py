"""What the user gives: the column's properties (with their units) and the pulses."""
