"""The figures of a run (the paper's Figs. 2 to 5 and the residual) and of a diagnosed log.
Each plot function takes ``ax=None`` and returns what it drew.
"""
