"""The paper's experiments by name, each a module with a ``reproduce`` function that runs its
episodes (resumable, on any executor) and writes its table and figures beside the records.

``table1`` (Table I and its Scenario 1 sweep), ``ablation`` (Table I as the authors ran it),
``cartpole`` (Fig. 5 and the sensitivity to the model), ``unknown_worlds`` (Tables II and III),
``corridor`` (the pedestrian corridor). The paper's own numbers are in :mod:`.paper`.
"""
