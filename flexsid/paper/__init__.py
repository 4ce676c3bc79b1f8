"""The paper's examples (Schwertassek, v. Dombrowski, Wallrapp 1999) end to end: reduction, system, results."""
