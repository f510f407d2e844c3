"""Figures in the manner of the paper. matplotlib is imported only here."""
