"""Figures people would rather look at than read: contact sheets, galleries, training curves."""

from hoi.viz.contact_sheet import contact_sheet, write_png

__all__ = ["contact_sheet", "write_png"]
