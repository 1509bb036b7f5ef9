# DMP parameters of one arm (or any stacked set of joints), docs/design.md §4 and §6.
# The weights stack the joints in blocks: weights[j * num_basis + i] = w_{i,j} (thesis 34-35).

string[] joint_names           # the d joints, in block order of the weights
uint32 num_basis               # N_f, basis functions per joint (or per latent dimension)
float64[] weights              # d * num_basis values, or latent_dims * num_basis with a coordination matrix
uint32 latent_dims             # r; 0 = no coordination matrix, the weights are per joint
float64[] coordination_matrix  # Omega, d x r row-major (d * latent_dims values); empty when latent_dims = 0
float64[] start                # y_0 per joint (rad)
float64[] start_velocity       # ydot_0 per joint (rad/s); empty = zero
float64[] goal                 # g per joint (rad)
float64 duration               # tau, the movement duration (s), > 0
float64 dt                     # integration and output sample period (s), > 0
float64 alpha_z                # transformation system gain (thesis default 12)
float64 beta_z                 # transformation system gain (default alpha_z / 4)
float64 alpha_x                # canonical system decay (default 2.5)
bool amplitude_scaling         # multiply the forcing term by (g - y_0), eq 11 (off by default)
