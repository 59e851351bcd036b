"""fmu: FMI co-simulation: FMU export of a plant, FMU import through fmpy, Python components, master."""
