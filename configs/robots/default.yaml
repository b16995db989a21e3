# The pair of robots (joinjax.robots.REGISTRY): any anchor arm, any mobile complement.
#   joinjax plan scene=pour robots.anchor=jaco2 robots.complement=tiago
# An unknown name, or a robot that cannot take the role, is a one-line error naming the valid ones.
anchor: kinova_gen3    # the arm on the wheelchair: kinova_gen3 | jaco2
complement: stretch3   # the mobile helper: stretch3 | tiago
