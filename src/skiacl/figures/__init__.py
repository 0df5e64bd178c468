"""The figure kit and the figures: matplotlib lives here and nowhere below.

- :mod:`.kit` — colours, the style context, the corner note, :func:`~.kit.save_figure`;
- :mod:`.skier` — the one skier drawing (stick figure, skis, snow, schematic muscles) that the
  figures and the animations share;
- :mod:`.captions` — every report caption and the one SYNTHETIC disclaimer;
- one module per figure family: :mod:`.model` (Figure 1), :mod:`.study` (Figures 2, 3 and the
  sweep), :mod:`.reference`, :mod:`.acl`, :mod:`.risk`, :mod:`.convergence`,
  :mod:`.sensitivity`, and :mod:`.animate` (landings as GIF/MP4).

Submodules are imported explicitly.
"""
