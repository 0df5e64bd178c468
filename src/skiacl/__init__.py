"""skiacl: Monte Carlo optimal-control study of ACL-injury-prone ski jump landings.

Reproduces, as open software, Heinrich, Mössner, van den Bogert, Nachbauer et al. (2019),
Computer Methods in Biomechanics and Biomedical Engineering 22(1):3-10,
doi:10.1080/10255842.2018.1522534.
"""

__version__ = "0.12.0"
