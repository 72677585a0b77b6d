"""Data: the on-disk scene format (`format`) shared by simulator and training, and the datasets."""
