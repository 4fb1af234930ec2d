"""The core: the SEC model and everything that reads, writes, checks or draws one.

Holds the model (:mod:`.model`, :mod:`.relations`, :mod:`.errors`), the JSON
document (:mod:`.document`), the text form (:mod:`.textformat`), the shipped
schemas (:mod:`.schema`), validation and its rule registry (:mod:`.validation`,
:mod:`.rules`), the Fig. 1 pictures (:mod:`.drawing`) and the I/O utilities
(:mod:`.atomic` writes, :mod:`.limits`, :mod:`.terminal` escaping,
:mod:`.stdin`, :mod:`.jsonsafe` guarded JSON).

May import: nothing of sec_format but itself (and ``sec_format._version``).
Rule sets of higher layers register by module name (:data:`.rules._PROVIDERS`).
"""
