# The feasibility classifier's keys, shared by every model that plans with it: composed into
# conf/model/*.yaml by their defaults lists (declared once, gandi/learn/options.py Feasibility).
feasibility: false       # true: weigh the candidates by P_hat(feasible) ** feasibility_power (sir: w_hat times it),
                         #   P_hat a classifier fit on every draw of the experience's searches, the refused ones
                         #   included (gandi/learn/classifiers/feasibility.py; checkpoints/feasibility.pt)
feasibility_power: 1.0   # the exponent of P_hat; 1 for sir: the product, the on-target density among the draws
