"""Leader path planning.

Field model, boustrophedon coverage route, improved APF with loop force, A* baseline, time law.
"""
