/* Generated from modelDescription.xml by `python -m trms codegen`. Do not edit. */

#ifndef TRMS_VARS_H
#define TRMS_VARS_H

#include <stddef.h>

enum { TRMS_N_VARS = 107, TRMS_NU = 2, TRMS_NY = 8 };

/* Value references: the index of the variable in modelDescription.xml. */
typedef enum trms_vr {
    TRMS_VR_u_m = 0,
    TRMS_VR_u_t = 1,
    TRMS_VR_psi = 2,
    TRMS_VR_phi = 3,
    TRMS_VR_psi_dot = 4,
    TRMS_VR_phi_dot = 5,
    TRMS_VR_omega_m = 6,
    TRMS_VR_omega_t = 7,
    TRMS_VR_i_m = 8,
    TRMS_VR_i_t = 9,
    TRMS_VR_psi_start = 10,
    TRMS_VR_phi_start = 11,
    TRMS_VR_psi_dot_start = 12,
    TRMS_VR_phi_dot_start = 13,
    TRMS_VR_omega_m_start = 14,
    TRMS_VR_omega_t_start = 15,
    TRMS_VR_I_m1 = 16,
    TRMS_VR_I_t1 = 17,
    TRMS_VR_I_psi = 18,
    TRMS_VR_I_phi = 19,
    TRMS_VR_I_c = 20,
    TRMS_VR_f_vpsi = 21,
    TRMS_VR_f_cpsi = 22,
    TRMS_VR_f_vphi = 23,
    TRMS_VR_f_cphi = 24,
    TRMS_VR_f_vm = 25,
    TRMS_VR_f_vt = 26,
    TRMS_VR_C_Tm_pos = 27,
    TRMS_VR_C_Tm_neg = 28,
    TRMS_VR_C_Rm_pos = 29,
    TRMS_VR_C_Rm_neg = 30,
    TRMS_VR_C_Qm_pos = 31,
    TRMS_VR_C_Qm_neg = 32,
    TRMS_VR_C_Tt_pos = 33,
    TRMS_VR_C_Tt_neg = 34,
    TRMS_VR_C_Rt = 35,
    TRMS_VR_C_Qt = 36,
    TRMS_VR_C_c = 37,
    TRMS_VR_phi_0 = 38,
    TRMS_VR_G_c = 39,
    TRMS_VR_G_s = 40,
    TRMS_VR_H_c = 41,
    TRMS_VR_H_s = 42,
    TRMS_VR_l_m = 43,
    TRMS_VR_l_t = 44,
    TRMS_VR_R_m = 45,
    TRMS_VR_R_t = 46,
    TRMS_VR_k_vm = 47,
    TRMS_VR_k_vt = 48,
    TRMS_VR_k_tm = 49,
    TRMS_VR_k_tt = 50,
    TRMS_VR_k_um = 51,
    TRMS_VR_k_ut = 52,
    TRMS_VR_u_max = 53,
    TRMS_VR_v_c = 54,
    TRMS_VR_rel_tol = 55,
    TRMS_VR_abs_tol = 56,
    TRMS_VR_h_fixed = 57,
    TRMS_VR_solver = 58,
    TRMS_VR_max_steps = 59,
    TRMS_VR_full_rotor_dynamics = 60,
    TRMS_VR_T_d = 61,
    TRMS_VR_n_delay_max = 62,
    TRMS_VR_u_dz_m = 63,
    TRMS_VR_u_dz_t = 64,
    TRMS_VR_u_sat_m = 65,
    TRMS_VR_u_sat_t = 66,
    TRMS_VR_psi_offset = 67,
    TRMS_VR_phi_offset = 68,
    TRMS_VR_c_dpsi = 69,
    TRMS_VR_c_dphi = 70,
    TRMS_VR_C_c3 = 71,
    TRMS_VR_k_inm = 72,
    TRMS_VR_k_int = 73,
    TRMS_VR_f_cm = 74,
    TRMS_VR_f_ct = 75,
    TRMS_VR_f_spsi = 76,
    TRMS_VR_v_spsi = 77,
    TRMS_VR_f_sphi = 78,
    TRMS_VR_v_sphi = 79,
    TRMS_VR_g_psi_psi = 80,
    TRMS_VR_g_psi_sinpsi = 81,
    TRMS_VR_g_psi_cospsi = 82,
    TRMS_VR_g_psi_psidot = 83,
    TRMS_VR_g_psi_psidot3 = 84,
    TRMS_VR_g_psi_phi = 85,
    TRMS_VR_g_phi_phi = 86,
    TRMS_VR_g_phi_sinphi = 87,
    TRMS_VR_g_phi_cosphi = 88,
    TRMS_VR_g_phi_phidot = 89,
    TRMS_VR_g_phi_phidot3 = 90,
    TRMS_VR_g_phi_psi = 91,
    TRMS_VR_lock_psi = 92,
    TRMS_VR_lock_phi = 93,
    TRMS_VR_C_psi3 = 94,
    TRMS_VR_psi_min = 95,
    TRMS_VR_psi_max = 96,
    TRMS_VR_k_stop_psi = 97,
    TRMS_VR_phi_min = 98,
    TRMS_VR_phi_max = 99,
    TRMS_VR_k_stop_phi = 100,
    TRMS_VR_c_stop = 101,
    TRMS_VR_v_cr = 102,
    TRMS_VR_psi_ddot = 103,
    TRMS_VR_phi_ddot = 104,
    TRMS_VR_omega_m_dot = 105,
    TRMS_VR_omega_t_dot = 106,
} trms_vr;

/* Positions in the input vector u[] and the output vector y[]. */
enum {
    TRMS_U_u_m = 0,
    TRMS_U_u_t = 1,
    TRMS_Y_psi = 0,
    TRMS_Y_phi = 1,
    TRMS_Y_psi_dot = 2,
    TRMS_Y_phi_dot = 3,
    TRMS_Y_omega_m = 4,
    TRMS_Y_omega_t = 5,
    TRMS_Y_i_m = 6,
    TRMS_Y_i_t = 7,
};

/* Every parameter of the FMU; defaults in trms_default_params(), descriptions in
 * modelDescription.xml. */
typedef struct trms_params {
    double psi_start; /* [rad] */
    double phi_start; /* [rad] */
    double psi_dot_start; /* [rad/s] */
    double phi_dot_start; /* [rad/s] */
    double omega_m_start; /* [rad/s] */
    double omega_t_start; /* [rad/s] */
    double I_m1; /* [kg.m2] */
    double I_t1; /* [kg.m2] */
    double I_psi; /* [kg.m2] */
    double I_phi; /* [kg.m2] */
    double I_c; /* [kg.m2] */
    double f_vpsi; /* [N.m.s/rad] */
    double f_cpsi; /* [N.m] */
    double f_vphi; /* [N.m.s/rad] */
    double f_cphi; /* [N.m] */
    double f_vm; /* [N.m.s/rad] */
    double f_vt; /* [N.m.s/rad] */
    double C_Tm_pos; /* [N.s2/rad2] */
    double C_Tm_neg; /* [N.s2/rad2] */
    double C_Rm_pos; /* [N.m.s2/rad2] */
    double C_Rm_neg; /* [N.m.s2/rad2] */
    double C_Qm_pos; /* [N.m.s2/rad2] */
    double C_Qm_neg; /* [N.m.s2/rad2] */
    double C_Tt_pos; /* [N.s2/rad2] */
    double C_Tt_neg; /* [N.s2/rad2] */
    double C_Rt; /* [N.m.s2/rad2] */
    double C_Qt; /* [N.m.s2/rad2] */
    double C_c; /* [N.m/rad] */
    double phi_0; /* [rad] */
    double G_c; /* [N.m] */
    double G_s; /* [N.m] */
    double H_c; /* [kg.m2] */
    double H_s; /* [kg.m2] */
    double l_m; /* [m] */
    double l_t; /* [m] */
    double R_m; /* [Ohm] */
    double R_t; /* [Ohm] */
    double k_vm; /* [V.s/rad] */
    double k_vt; /* [V.s/rad] */
    double k_tm; /* [N.m/A] */
    double k_tt; /* [N.m/A] */
    double k_um; /* [1] */
    double k_ut; /* [1] */
    double u_max; /* [V] */
    double v_c; /* [rad/s] */
    double rel_tol; /* [1] */
    double abs_tol; /* [1] */
    double h_fixed; /* [s] */
    int solver;
    int max_steps;
    int full_rotor_dynamics;
    double T_d; /* [s] */
    int n_delay_max;
    double u_dz_m; /* [V] */
    double u_dz_t; /* [V] */
    double u_sat_m; /* [V] */
    double u_sat_t; /* [V] */
    double psi_offset; /* [rad] */
    double phi_offset; /* [rad] */
    double c_dpsi; /* [N.m.s2/rad2] */
    double c_dphi; /* [N.m.s2/rad2] */
    double C_c3; /* [N.m/rad3] */
    double k_inm; /* [N.s2/(m.rad)] */
    double k_int; /* [N.s2/(m.rad)] */
    double f_cm; /* [N.m] */
    double f_ct; /* [N.m] */
    double f_spsi; /* [N.m] */
    double v_spsi; /* [rad/s] */
    double f_sphi; /* [N.m] */
    double v_sphi; /* [rad/s] */
    double g_psi_psi; /* [N.m/rad] */
    double g_psi_sinpsi; /* [N.m] */
    double g_psi_cospsi; /* [N.m] */
    double g_psi_psidot; /* [N.m.s/rad] */
    double g_psi_psidot3; /* [N.m.s3/rad3] */
    double g_psi_phi; /* [N.m/rad] */
    double g_phi_phi; /* [N.m/rad] */
    double g_phi_sinphi; /* [N.m] */
    double g_phi_cosphi; /* [N.m] */
    double g_phi_phidot; /* [N.m.s/rad] */
    double g_phi_phidot3; /* [N.m.s3/rad3] */
    double g_phi_psi; /* [N.m/rad] */
    int lock_psi;
    int lock_phi;
    double C_psi3; /* [N.m/rad3] */
    double psi_min; /* [rad] */
    double psi_max; /* [rad] */
    double k_stop_psi; /* [N.m/rad] */
    double phi_min; /* [rad] */
    double phi_max; /* [rad] */
    double k_stop_phi; /* [N.m/rad] */
    double c_stop; /* [s/rad] */
    double v_cr; /* [rad/s] */
} trms_params;

typedef enum trms_kind { TRMS_REAL = 0, TRMS_INTEGER = 1, TRMS_BOOLEAN = 2 } trms_kind;
typedef enum trms_causality { TRMS_INPUT = 0, TRMS_OUTPUT = 1, TRMS_PARAMETER = 2, TRMS_LOCAL = 3 } trms_causality;

typedef struct trms_var_info {
    const char *name;
    trms_kind kind;
    trms_causality causality;
    size_t index; /* byte offset in trms_params, position in u[] / y[], or for a local (a state
                   * derivative) the position of its state in x[] and dx[] */
    double min;   /* the min and max of modelDescription.xml; -HUGE_VAL, HUGE_VAL when */
    double max;   /* it declares none (and for Booleans) */
} trms_var_info;

extern const trms_var_info trms_vars[TRMS_N_VARS];
extern const char trms_guid[];
void trms_default_params(trms_params *p);

#endif
