"""The inputs a run is made of, read from their files and checked key by key: vehicles,
calibrations, scenarios, drive cycles, the EPA's records, cars derived from a base car, a car's
shift schedule designed from its data.
"""
