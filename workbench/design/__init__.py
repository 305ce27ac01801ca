"""Design tools: trim and linearisation, Nomoto, frequency analysis, model reduction,
manoeuvres, requirements.
"""
