"""Files: YAML read strictly and within limits, results written atomically, and the output
folder of a run (written aside, published whole, locked).
"""
