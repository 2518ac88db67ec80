"""The verify pipeline, in the order data flows through it (no module imports one above it):

    dl.pipeline.locate    a model name or path -> (.kyx file, proof script); proof-script loading
                          and the static dependencies between proof scripts (``--changed``)
    dl.parse              .kyx text -> an Archive whose entries have stable positions
    dl.verify             plan one entry (proof script / its own tactic / auto), run the proof
                          through the kernel: a ProofSession (tactics produce proofs, nothing more)
    dl.pipeline.verdict   compare the kernel's conclusion with the expanded Problem and decide
                          proved / refuted / open / error — the only place that says ``proved``
    dl.pipeline.results   EntryResult / FileResult: what reports (dl.report, dl.gate) read
    dl.pipeline.reads     what a proof script read while it ran, recorded (``--changed``)
    dl.pipeline.changes   ``--changed REV``: git's changes and the records -> models to verify
    dl.pipeline.merge_checks  what ``dl report merge`` checks of shard reports (signatures,
                          contents, problems against the files) and takes on trust
    dl.gate               the CI layer: plan of work items (file, position), shards, jobs,
                          cache, JUnit/JSON, merge (signed reports: dl.report.signing),
                          ``--changed``

Entries are identified by their 0-based position in their file everywhere; a name is only a
label (two entries may share one).
"""
