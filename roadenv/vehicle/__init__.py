"""The seed paper's 7-DOF full-vehicle ride model (section 7, eqs. 21-23, Table 1)."""
