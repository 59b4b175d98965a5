/* Generated from modelDescription.xml by `python -m trms codegen`. Do not edit. */

#include "trms_vars.h"

const char trms_guid[] = "{3f6b2c0e-7a51-4d8e-9b6f-1c2d3e4f5a60}";

const trms_var_info trms_vars[TRMS_N_VARS] = {
    {"u_m", TRMS_REAL, TRMS_INPUT, 0},
    {"u_t", TRMS_REAL, TRMS_INPUT, 1},
    {"psi", TRMS_REAL, TRMS_OUTPUT, 0},
    {"phi", TRMS_REAL, TRMS_OUTPUT, 1},
    {"psi_dot", TRMS_REAL, TRMS_OUTPUT, 2},
    {"phi_dot", TRMS_REAL, TRMS_OUTPUT, 3},
    {"omega_m", TRMS_REAL, TRMS_OUTPUT, 4},
    {"omega_t", TRMS_REAL, TRMS_OUTPUT, 5},
    {"i_m", TRMS_REAL, TRMS_OUTPUT, 6},
    {"i_t", TRMS_REAL, TRMS_OUTPUT, 7},
    {"psi_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_start)},
    {"phi_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_start)},
    {"psi_dot_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_dot_start)},
    {"phi_dot_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_dot_start)},
    {"omega_m_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, omega_m_start)},
    {"omega_t_start", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, omega_t_start)},
    {"I_m1", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_m1)},
    {"I_t1", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_t1)},
    {"I_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_psi)},
    {"I_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_phi)},
    {"I_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, I_c)},
    {"f_vpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vpsi)},
    {"f_cpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_cpsi)},
    {"f_vphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vphi)},
    {"f_cphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_cphi)},
    {"f_vm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vm)},
    {"f_vt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_vt)},
    {"C_Tm_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tm_pos)},
    {"C_Tm_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tm_neg)},
    {"C_Rm_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Rm_pos)},
    {"C_Rm_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Rm_neg)},
    {"C_Qm_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Qm_pos)},
    {"C_Qm_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Qm_neg)},
    {"C_Tt_pos", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tt_pos)},
    {"C_Tt_neg", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Tt_neg)},
    {"C_Rt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Rt)},
    {"C_Qt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_Qt)},
    {"C_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_c)},
    {"phi_0", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_0)},
    {"G_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, G_c)},
    {"G_s", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, G_s)},
    {"H_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, H_c)},
    {"H_s", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, H_s)},
    {"l_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, l_m)},
    {"l_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, l_t)},
    {"R_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, R_m)},
    {"R_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, R_t)},
    {"k_vm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_vm)},
    {"k_vt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_vt)},
    {"k_tm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_tm)},
    {"k_tt", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_tt)},
    {"k_um", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_um)},
    {"k_ut", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_ut)},
    {"u_max", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_max)},
    {"v_c", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_c)},
    {"rel_tol", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, rel_tol)},
    {"abs_tol", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, abs_tol)},
    {"h_fixed", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, h_fixed)},
    {"solver", TRMS_INTEGER, TRMS_PARAMETER, offsetof(trms_params, solver)},
    {"max_steps", TRMS_INTEGER, TRMS_PARAMETER, offsetof(trms_params, max_steps)},
    {"full_rotor_dynamics", TRMS_BOOLEAN, TRMS_PARAMETER, offsetof(trms_params, full_rotor_dynamics)},
    {"T_d", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, T_d)},
    {"n_delay_max", TRMS_INTEGER, TRMS_PARAMETER, offsetof(trms_params, n_delay_max)},
    {"u_dz_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_dz_m)},
    {"u_dz_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_dz_t)},
    {"u_sat_m", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_sat_m)},
    {"u_sat_t", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, u_sat_t)},
    {"psi_offset", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, psi_offset)},
    {"phi_offset", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, phi_offset)},
    {"c_dpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, c_dpsi)},
    {"c_dphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, c_dphi)},
    {"C_c3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_c3)},
    {"k_inm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_inm)},
    {"k_int", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, k_int)},
    {"f_cm", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_cm)},
    {"f_ct", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_ct)},
    {"f_spsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_spsi)},
    {"v_spsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_spsi)},
    {"f_sphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, f_sphi)},
    {"v_sphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, v_sphi)},
    {"g_psi_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_psi)},
    {"g_psi_sinpsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_sinpsi)},
    {"g_psi_cospsi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_cospsi)},
    {"g_psi_psidot", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_psidot)},
    {"g_psi_psidot3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_psidot3)},
    {"g_psi_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_psi_phi)},
    {"g_phi_phi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_phi)},
    {"g_phi_sinphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_sinphi)},
    {"g_phi_cosphi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_cosphi)},
    {"g_phi_phidot", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_phidot)},
    {"g_phi_phidot3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_phidot3)},
    {"g_phi_psi", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, g_phi_psi)},
    {"lock_psi", TRMS_BOOLEAN, TRMS_PARAMETER, offsetof(trms_params, lock_psi)},
    {"lock_phi", TRMS_BOOLEAN, TRMS_PARAMETER, offsetof(trms_params, lock_phi)},
    {"C_psi3", TRMS_REAL, TRMS_PARAMETER, offsetof(trms_params, C_psi3)},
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
}
