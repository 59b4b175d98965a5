/* Generated from modelDescription.xml by `python -m trms codegen`. Do not edit. */

#include <math.h>

#include "trms_vars.h"

const char trms_guid[] = "{5a7d2e91-c4b3-4f6a-8e2d-0b1c9f3a7e45}";

const trms_var_info trms_vars[TRMS_N_VARS] = {
    {"u_m", TRMS_REAL, TRMS_INPUT, 0, -HUGE_VAL, HUGE_VAL},
    {"u_t", TRMS_REAL, TRMS_INPUT, 1, -HUGE_VAL, HUGE_VAL},
    {"psi", TRMS_REAL, TRMS_OUTPUT, 0, -HUGE_VAL, HUGE_VAL},
    {"phi", TRMS_REAL, TRMS_OUTPUT, 1, -HUGE_VAL, HUGE_VAL},
    {"psi_dot", TRMS_REAL, TRMS_OUTPUT, 2, -HUGE_VAL, HUGE_VAL},
    {"phi_dot", TRMS_REAL, TRMS_OUTPUT, 3, -HUGE_VAL, HUGE_VAL},
    {"omega_m", TRMS_REAL, TRMS_OUTPUT, 4, -HUGE_VAL, HUGE_VAL},
    {"omega_t", TRMS_REAL, TRMS_OUTPUT, 5, -HUGE_VAL, HUGE_VAL},
    {"i_m", TRMS_REAL, TRMS_OUTPUT, 6, -HUGE_VAL, HUGE_VAL},
    {"i_t", TRMS_REAL, TRMS_OUTPUT, 7, -HUGE_VAL, HUGE_VAL},
    {"psi_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_start), -6.283185307179586, 6.283185307179586},
    {"phi_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_start), -6.283185307179586, 6.283185307179586},
    {"psi_dot_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_dot_start), -HUGE_VAL, HUGE_VAL},
    {"phi_dot_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_dot_start), -HUGE_VAL, HUGE_VAL},
    {"omega_m_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, omega_m_start), -HUGE_VAL, HUGE_VAL},
    {"omega_t_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, omega_t_start), -HUGE_VAL, HUGE_VAL},
    {"I_m1", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_m1), 0.0, HUGE_VAL},
    {"I_t1", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_t1), 0.0, HUGE_VAL},
    {"I_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_psi), 0.0, HUGE_VAL},
    {"I_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_phi), 0.0, HUGE_VAL},
    {"I_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_c), -HUGE_VAL, HUGE_VAL},
    {"f_vpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vpsi), 0.0, HUGE_VAL},
    {"f_cpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_cpsi), 0.0, HUGE_VAL},
    {"f_vphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vphi), 0.0, HUGE_VAL},
    {"f_cphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_cphi), 0.0, HUGE_VAL},
    {"f_vm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vm), 0.0, HUGE_VAL},
    {"f_vt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vt), 0.0, HUGE_VAL},
    {"C_Tm_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tm_pos), 0.0, HUGE_VAL},
    {"C_Tm_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tm_neg), 0.0, HUGE_VAL},
    {"C_Rm_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Rm_pos), 0.0, HUGE_VAL},
    {"C_Rm_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Rm_neg), 0.0, HUGE_VAL},
    {"C_Qm_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Qm_pos), 0.0, HUGE_VAL},
    {"C_Qm_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Qm_neg), 0.0, HUGE_VAL},
    {"C_Tt_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tt_pos), 0.0, HUGE_VAL},
    {"C_Tt_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tt_neg), 0.0, HUGE_VAL},
    {"C_Rt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Rt), 0.0, HUGE_VAL},
    {"C_Qt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Qt), 0.0, HUGE_VAL},
    {"C_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_c), 0.0, HUGE_VAL},
    {"phi_0", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_0), -6.283185307179586, 6.283185307179586},
    {"G_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, G_c), -HUGE_VAL, HUGE_VAL},
    {"G_s", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, G_s), -HUGE_VAL, HUGE_VAL},
    {"H_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, H_c), -HUGE_VAL, HUGE_VAL},
    {"H_s", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, H_s), -HUGE_VAL, HUGE_VAL},
    {"l_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, l_m), 0.0, HUGE_VAL},
    {"l_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, l_t), 0.0, HUGE_VAL},
    {"R_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, R_m), 0.0, HUGE_VAL},
    {"R_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, R_t), 0.0, HUGE_VAL},
    {"k_vm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_vm), 0.0, HUGE_VAL},
    {"k_vt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_vt), 0.0, HUGE_VAL},
    {"k_tm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_tm), 0.0, HUGE_VAL},
    {"k_tt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_tt), 0.0, HUGE_VAL},
    {"k_um", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_um), -HUGE_VAL, HUGE_VAL},
    {"k_ut", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_ut), -HUGE_VAL, HUGE_VAL},
    {"u_max", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_max), 0.0, HUGE_VAL},
    {"v_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_c), 0.0, HUGE_VAL},
    {"rel_tol", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, rel_tol), 0.0, 1.0},
    {"abs_tol", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, abs_tol), 0.0, HUGE_VAL},
    {"h_fixed", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, h_fixed), 0.0, HUGE_VAL},
    {"solver", TRMS_INTEGER, TRMS_PARAMETER, offsetof(trms_params, solver), 0.0, 1.0},
    {"max_steps", TRMS_INTEGER, TRMS_PARAMETER, offsetof(trms_params, max_steps), 1.0, HUGE_VAL},
    {"full_rotor_dynamics", TRMS_BOOLEAN, TRMS_PARAMETER, offsetof(trms_params, full_rotor_dynamics), -HUGE_VAL, HUGE_VAL},
    {"T_d", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, T_d), 0.0, HUGE_VAL},
    {"n_delay_max", TRMS_INTEGER, TRMS_PARAMETER, offsetof(trms_params, n_delay_max), 1.0, 1000000.0},
    {"u_dz_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_dz_m), 0.0, HUGE_VAL},
    {"u_dz_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_dz_t), 0.0, HUGE_VAL},
    {"u_sat_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_sat_m), 0.0, HUGE_VAL},
    {"u_sat_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_sat_t), 0.0, HUGE_VAL},
    {"psi_offset", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_offset), -6.283185307179586, 6.283185307179586},
    {"phi_offset", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_offset), -6.283185307179586, 6.283185307179586},
    {"c_dpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, c_dpsi), 0.0, HUGE_VAL},
    {"c_dphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, c_dphi), 0.0, HUGE_VAL},
    {"C_c3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_c3), 0.0, HUGE_VAL},
    {"k_inm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_inm), 0.0, HUGE_VAL},
    {"k_int", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_int), 0.0, HUGE_VAL},
    {"f_cm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_cm), 0.0, HUGE_VAL},
    {"f_ct", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_ct), 0.0, HUGE_VAL},
    {"f_spsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_spsi), 0.0, HUGE_VAL},
    {"v_spsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_spsi), 0.0, HUGE_VAL},
    {"f_sphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_sphi), 0.0, HUGE_VAL},
    {"v_sphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_sphi), 0.0, HUGE_VAL},
    {"g_psi_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_psi), -HUGE_VAL, HUGE_VAL},
    {"g_psi_sinpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_sinpsi), -HUGE_VAL, HUGE_VAL},
    {"g_psi_cospsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_cospsi), -HUGE_VAL, HUGE_VAL},
    {"g_psi_psidot", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_psidot), -HUGE_VAL, HUGE_VAL},
    {"g_psi_psidot3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_psidot3), -HUGE_VAL, HUGE_VAL},
    {"g_psi_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_phi), -HUGE_VAL, HUGE_VAL},
    {"g_phi_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_phi), -HUGE_VAL, HUGE_VAL},
    {"g_phi_sinphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_sinphi), -HUGE_VAL, HUGE_VAL},
    {"g_phi_cosphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_cosphi), -HUGE_VAL, HUGE_VAL},
    {"g_phi_phidot", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_phidot), -HUGE_VAL, HUGE_VAL},
    {"g_phi_phidot3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_phidot3), -HUGE_VAL, HUGE_VAL},
    {"g_phi_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_psi), -HUGE_VAL, HUGE_VAL},
    {"lock_psi", TRMS_BOOLEAN, TRMS_PARAMETER, offsetof(trms_params, lock_psi), -HUGE_VAL, HUGE_VAL},
    {"lock_phi", TRMS_BOOLEAN, TRMS_PARAMETER, offsetof(trms_params, lock_phi), -HUGE_VAL, HUGE_VAL},
    {"C_psi3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_psi3), -HUGE_VAL, HUGE_VAL},
    {"psi_min", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_min), -6.283185307179586, 6.283185307179586},
    {"psi_max", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_max), -6.283185307179586, 6.283185307179586},
    {"k_stop_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_stop_psi), 0.0, HUGE_VAL},
    {"phi_min", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_min), -6.283185307179586, 6.283185307179586},
    {"phi_max", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_max), -6.283185307179586, 6.283185307179586},
    {"k_stop_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_stop_phi), 0.0, HUGE_VAL},
    {"c_stop", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, c_stop), 0.0, HUGE_VAL},
    {"v_cr", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_cr), 0.0, HUGE_VAL},
    {"psi_ddot", TRMS_REAL, TRMS_LOCAL, 2, -HUGE_VAL, HUGE_VAL},
    {"phi_ddot", TRMS_REAL, TRMS_LOCAL, 3, -HUGE_VAL, HUGE_VAL},
    {"omega_m_dot", TRMS_REAL, TRMS_LOCAL, 4, -HUGE_VAL, HUGE_VAL},
    {"omega_t_dot", TRMS_REAL, TRMS_LOCAL, 5, -HUGE_VAL, HUGE_VAL},
};

void trms_default_params(trms_params *p)
{
    p->psi_start = 0.0;
    p->phi_start = 0.0;
    p->psi_dot_start = 0.0;
    p->phi_dot_start = 0.0;
    p->omega_m_start = 0.0;
    p->omega_t_start = 0.0;
    p->I_m1 = 0.000172;
    p->I_t1 = 3.24e-05;
    p->I_psi = 0.0656;
    p->I_phi = 0.0113;
    p->I_c = 0.0537;
    p->f_vpsi = 0.0024;
    p->f_cpsi = 0.000569;
    p->f_vphi = 0.03;
    p->f_cphi = 0.0003;
    p->f_vm = 3.89e-06;
    p->f_vt = 3.43e-06;
    p->C_Tm_pos = 1.53e-05;
    p->C_Tm_neg = 8.8e-06;
    p->C_Rm_pos = 4.9e-07;
    p->C_Rm_neg = 4.1e-07;
    p->C_Qm_pos = 4.9e-07;
    p->C_Qm_neg = 4.1e-07;
    p->C_Tt_pos = 3.25e-06;
    p->C_Tt_neg = 1.72e-06;
    p->C_Rt = 9.7e-08;
    p->C_Qt = 9.7e-08;
    p->C_c = 0.016;
    p->phi_0 = -0.4602;
    p->G_c = -0.275;
    p->G_s = 0.1536;
    p->H_c = -0.0012;
    p->H_s = 0.0012;
    p->l_m = 0.246;
    p->l_t = 0.282;
    p->R_m = 8.0;
    p->R_t = 8.0;
    p->k_vm = 0.0202;
    p->k_vt = 0.0202;
    p->k_tm = 0.0202;
    p->k_tt = 0.0202;
    p->k_um = 8.5;
    p->k_ut = 6.5;
    p->u_max = 2.5;
    p->v_c = 0.001;
    p->rel_tol = 1e-08;
    p->abs_tol = 1e-10;
    p->h_fixed = 0.001;
    p->solver = 0;
    p->max_steps = 100000;
    p->full_rotor_dynamics = 0;
    p->T_d = 0.0;
    p->n_delay_max = 1000;
    p->u_dz_m = 0.0;
    p->u_dz_t = 0.0;
    p->u_sat_m = 0.0;
    p->u_sat_t = 0.0;
    p->psi_offset = 0.0;
    p->phi_offset = 0.0;
    p->c_dpsi = 0.0;
    p->c_dphi = 0.0;
    p->C_c3 = 0.0;
    p->k_inm = 0.0;
    p->k_int = 0.0;
    p->f_cm = 0.0;
    p->f_ct = 0.0;
    p->f_spsi = 0.0;
    p->v_spsi = 0.05;
    p->f_sphi = 0.0;
    p->v_sphi = 0.05;
    p->g_psi_psi = 0.0;
    p->g_psi_sinpsi = 0.0;
    p->g_psi_cospsi = 0.0;
    p->g_psi_psidot = 0.0;
    p->g_psi_psidot3 = 0.0;
    p->g_psi_phi = 0.0;
    p->g_phi_phi = 0.0;
    p->g_phi_sinphi = 0.0;
    p->g_phi_cosphi = 0.0;
    p->g_phi_phidot = 0.0;
    p->g_phi_phidot3 = 0.0;
    p->g_phi_psi = 0.0;
    p->lock_psi = 0;
    p->lock_phi = 0;
    p->C_psi3 = 0.0;
    p->psi_min = -1.2217304763960306;
    p->psi_max = 1.2217304763960306;
    p->k_stop_psi = 0.0;
    p->phi_min = -2.9670597283903604;
    p->phi_max = 2.9670597283903604;
    p->k_stop_phi = 0.0;
    p->c_stop = 1.0;
    p->v_cr = 1.0;
}
