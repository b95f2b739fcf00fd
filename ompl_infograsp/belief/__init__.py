"""The pose belief: particles p^1..p^k (``particles``), the observation model h, Phi and J of Sec. II.A / Eq. 3 (``observation``) and the tactile particle filter (``filter``)."""
