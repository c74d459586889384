"""Figures and animations of runs, trees and datasets (matplotlib, imported lazily)."""
