"""The operators of the population-based optimizers, each defined once.

========================  ==================================================================
module                    operators
========================  ==================================================================
:mod:`.rng`               the run's generator inside kernels (:func:`generator_handle`)
:mod:`.indices`           uniform index from a uniform, distinct redraws
:mod:`.bounds`            midpoint repair, EA4eig's ``zrcad`` reflection, the CEC box
:mod:`.crossover`         binomial crossover (forced ``jrand``), eigenbasis crossover
:mod:`.mutation`          DE/rand/1/bin, current-to-pbest/1/bin with archive
:mod:`.parameters`        Cauchy scale factors, SHADE (F, CR) sampling, operator probabilities
:mod:`.memory`            success-history memories, weighted Lehmer mean
:mod:`.archive`           external archive (dedup by row hash, random truncation)
:mod:`.selection`         survivor replacement, population reduction
:mod:`.cma`               CMA-ES state, updates, eigendecomposition schedule
:mod:`.linalg`            fixed-order products and norms, symmetric eigensolver, QR
:mod:`.schedules`         population-size reduction (LPSR)
:mod:`.population`        initial populations (uniform, warm-start rows)
:mod:`.gsk`               gaining-sharing-knowledge trials and selection
========================  ==================================================================

Kernels are compiled with Numba and draw from the run's :class:`numpy.random.Generator`
through :func:`.rng.generator_handle` (the same bit generator, advanced in place).
"""
