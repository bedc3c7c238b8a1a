format_version: 2
model: rbf
length_unit: m
order: 1
rotation: rotvec
basis:
  type: monomial
  normalization:
    center: [-2.83147, 4.68962, 0.52154]
    half_extent: [1.07765, 3.03429, 4.71214]
  exponents: [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
coefficients:
  x: [-0.788486, -0.276527, -0.297451, -0.369015]
  y: [0.145495, -0.127053, 0.0423329, 0.15418]
  z: [-0.347766, -0.221738, -0.253894, -0.262547]
  wx: [-0.0220459, 0.0316246, 0.0227327, -0.0544618]
  wy: [-0.24899, -0.0916916, -0.0981488, -0.235876]
  wz: [0.0392719, 0.0172797, -0.0430229, 0.00136716]
rbf:
  kernel: r
  smoothing: 0.1
  centers: [[-0.728681, -0.96902, -0.989886], [-0.72086, -0.981802, -0.554144], [-0.744883, -1, -0.136792], [-0.464553, -0.420956, -0.974903], [-0.518361, -0.410983, -0.537476], [-0.524937, -0.428824, -0.120349], [-0.354501, -0.541688, 0.281795], [-0.651938, 0.242784, -0.995273], [-0.771352, 0.277843, -0.519203], [-0.726967, 0.253455, -0.0931792], [-0.382942, 0.115257, 0.322324], [-0.921228, 0.983453, -1], [-1, 1, -0.519811], [-0.956649, 0.960022, -0.0771557], [-0.653507, 0.933759, 0.376684], [1.0, 0.951434, 1], [0.951347, -0.896204, -0.9687], [0.937757, -0.897696, -0.546306], [0.932166, -0.907666, -0.134759], [0.881471, -0.937384, 0.285165], [0.963354, -0.262691, -0.948711], [0.941616, -0.255333, -0.541999], [0.955354, -0.279644, -0.134266]]
  weights:
    x: [0.0862136, 0.0472048, -0.217477, 0.520313, 0.0648805, -0.146615, 0.552671, 0.203014, -0.117566, -0.11666, 0.165151, 0.0160745, -0.168867, -0.218716, -0.342262, 0.683775, 0.164297, -0.0779939, 0.470543, -0.746426, -0.170619, -0.067492, -0.583444]
    y: [0.247589, -0.0532693, 0.396606, -0.422497, -0.143627, 0.510322, -0.815253, -0.293639, 0.134761, 0.314554, -0.613541, -0.0547044, 0.33662, -0.200974, 0.287679, 0.0217875, -0.0360323, 0.0198187, 0.0388256, 0.186814, -0.1433, 0.291846, -0.010385]
    z: [0.118231, 0.0914643, 0.0440252, 0.102387, 0.0195749, 0.113948, -0.258465, -0.293817, 0.436576, -0.0435165, -0.122631, -0.346375, 0.281047, -0.13093, -0.0599177, 0.37047, 0.0260458, 0.129389, 0.0950944, -0.207342, 0.134377, -0.0253019, -0.474334]
    wx: [0.0938509, -0.0562775, -0.0655625, -0.0213559, 0.0349658, -0.172128, 0.162651, 0.0114133, -0.118117, 0.0343536, 0.170683, 0.0106655, -0.0365295, 0.0770709, -0.0744466, -0.0287934, 0.0811932, -0.0221798, 0.0125402, -0.12242, -0.0149582, -0.0775447, 0.120927]
    wy: [0.181107, -0.0345076, 0.00176687, 0.00340984, 0.0637616, -0.0920788, -0.0169841, -0.234046, 0.285584, -0.113989, 0.116219, -0.192094, 0.288058, -0.20922, -0.0334831, 0.183543, 0.140386, -0.0699915, 0.121975, -0.207664, -0.0186257, 0.0898718, -0.252998]
    wz: [-0.261948, 0.201917, -0.232725, 0.217729, 0.0110259, -0.115732, 0.21829, 0.126097, 0.136432, -0.133568, 0.214188, -0.0832453, -0.128864, 0.115858, -0.152697, 0.0031678, 0.0293034, -0.0477483, 0.156126, -0.161821, -0.0348585, -0.0429369, -0.0339901]
volume:
  min: [-3.90913, 1.65533, -4.1906]
  max: [-1.75382, 7.72392, 5.23368]
  margin: 0
  max_position_correction: 2.85716
  max_rotation_correction: 0.864839
  hull_center: [-2.95134, 4.23159, -1.02055]
  hull: [[0.125337, 0.991963, -0.017309, 7.20525], [0.999829, -0.0177927, 0.00510185, -1.86162], [0.122338, -0.992229, -0.022671, -2.08428], [-0.998886, -0.0468693, -0.00543465, 3.55324], [-0.998704, -0.0352744, -0.0366852, 3.70233], [0.998963, -0.0374704, 0.0258731, -1.90048], [0.129388, -0.991406, -0.0193173, -2.10895], [0.85422, -0.519911, -0.00010807, -2.56687], [-0.125806, 0.990344, 0.0582403, 8.02884], [-0.561254, -0.615308, 0.553526, 0.953065], [-0.418048, -0.453351, 0.787216, 1.41838], [-0.9575, -0.0960774, 0.271961, 3.28724], [-0.848602, -0.112701, 0.516887, 3.33963], [0.0708016, -0.000744228, -0.99749, 3.90361], [0.0560469, -0.0081534, -0.998395, 3.91932], [0.0198325, -0.0073484, -0.999776, 4.05743], [0.999977, -0.00665125, -0.00163211, -1.81271], [0.203071, 0.0465579, -0.978057, 3.67932], [0.870424, 0.455597, -0.186527, 0.949069], [-0.999026, -0.0392841, 0.0200911, 3.56316], [-0.987782, -0.044954, 0.149217, 3.49702], [-0.157946, 0.985571, 0.0608541, 8.11258]]
error_model:
  source: 5-fold cross-validation over stations
  position_rms: 0.5011
  rotation_rms: 0.121028
  spacing: 1.80592
  position_gradient: 0.202803
  rotation_gradient: 0.0911873
  stations: [[-3.61674, 1.74933, -4.14294], [-3.60831, 1.71055, -2.08966], [-3.6342, 1.65533, -0.123044], [-3.3321, 3.41232, -4.07234]]
  station_position_error: [0.279828, 0.0153834, 0.278305, 0.193233]
  station_rotation_error: [0.146497, 0.0351498, 0.12918, 0.0580788]
compiled:
  form: tricubic
  lower: [-1.1, -1.1, -1.1]
  upper: [1.1, 1.1, 1.1]
  cells: [2, 2, 2]
  max_position_deviation: 0.497281
  max_rotation_deviation: 0.135472
  position_tolerance: 27.1331
  rotation_tolerance: 8.13568
  check_points: 95
  values: !!binary |
    usH4IijH8D/p8y5Z92KyP5jZZML35vI/uKjNhS+Omr8aqAEGakTkP/Akiq1xvaI/9xywWWvn5j+I
    UeX1R3elvxAQ+Ogzju0/gFS39sOpXb8IXw7vcJPgP2pYkuxnQqg/ek/zzGcz4D8AZVKeaznEv6ry
    DK8lAec/1FAbgUmllT+thGfxm7LbP/7ZpPu2Kqs/sEDwd9ab2D+Jq2XDkuLTvwTxvR9FeeE/yE3D
    J3aXqT8Z2oF+jpbXP3Ahg3L4hrI/oIuEJKPQyz94beiR4QHfv8XL7idT79Y/TjkPJxm5tj/tXrEv
    QlbTP1hyidg3D7s//AAwKgDl5j8dTMYGEKHFPx5FvI3h6u0/gMHT0FO9Yz+zmJ0mNIfhP+Fvz5od
    OKW/YKpcdO7S0z9YSSUeaJ+7PxCN4ER3V+U/wIcc6PKmlz/P3kam3FDbPySTTqmq7qm/6Mcj5OXc
    uz/gypYa8h+UP0AFrWkdg90/Flvpf5/9pD/hb3+SYrnVP8xxLBTIjau/WGLtLDqEsj+0PeNAOZDG
    vwU112LKjtI/jhg1NbfIsD8LYbXfoE/RPwDfU2np7oa/uAHJ49qlsr+jUZ/RwELZv1RohwT4tLk/
    MLXuJ6GVuz9eHIO5OBPKP04X2SNMcKU/MTq+QQwx4D8AAdL6BiDQP72b8+diZ+g/wl01unWJoT/E
    QhoLHSHgP/VptGj5lry/WBvrET/xtz8OIhUloA7QP/wHYpKEe+E/eaX4FtMSsD8ClVJzhgvbP446
    t4OBl8O/0ArN4LyJwL+tYaYkvMXFP2ISbWnka9Q/6CGUP/rXtD+U5TcGI93UPzLvPBxzhMO/uO8q
    UG/Sx7+Iq/a5Fxuyvyi0rMsGSLU/5HQ0lopbuj9l0Sso2LHLP5Rca1Z40rO/UED1y4qG2L/yf+LG
    xjzUv5iwgfL7TcO/v8b1bGy1wT/Kwr3P3sy9Pwit5HCuQIq/3P+/vw+31z8AACtS+fjQP56rqHS8
    6uI/VG28t3APrz+QkES0VevcP4Bsq/caYsG/gLXDzETgoT9Sf2qMdBPMP1r/WNvtoNo/1k7XbjfQ
    tz8CnB943/rYP8EKdIh3UsO/2lzhcdgr0L+R6PF6N5HAP5A0Pw3YYcQ/YaMYttXzvT+ighcCgwDS
    PzP7cmS3cMO/fvbTUFax3r/0wJnN5B+vv7SHDZT+vsG/PASEva4Twj8olSZ6V2fCP+Js7R7EU7u/
    uevKycwK6L/gzbAKXHjRvyaNQ7RJ4Nq/AaNQbQgkxj9gSMFGYqKSP/xQqXgVWqy/sEQIOtKexD8q
    swIZ4q/QP2A9JBN209U/iODBF2MltT8f88vZQcPWP/SwOi8kXMO/eAQ/EFTTwr+wZYZWjAnFP0T9
    v7xAfME/VIop5PKJvT8NN53Jo5XRP6Pri020i8K/ShtQFZi03r/gBLPiFKauP0AdcbX5EMC/738o
    /iZ+wj++pazof+3EPw6GHYXH9MG/wZmXchjm6b8erizMuZu1v5Zjxup3G9u/4as5KGkwxj/Yzow/
    1CCgP8Z025b3uL6/SmIrz+Ea8r+MNhYK60jQv5luPeYM0ua/jK9joMVJyj+8Seop5oG4vwQC544J
    kLa/MXOoCcPY5T+8AzBWRMPLP26xBB6Nq+w/RHRDvyhStL88qTBXW1bYP6AuyZcLKKU/Dgqk2epT
    1j+UA4zOTn61P+hmeiD5VOQ/YXppf879qb//tpwfNfzQP2pZbgUbBq4/9j8pvapIxz+kfeQDAp+X
    v0/NdVjH9d0/9r9ohgSnnL/UmkuiSNXJP3oCNJ416aw/TMZe2sUmvj98ghEEWfHGvyTK1ZxgG9U/
    gJpNP7bbV79EhHC+dv7DP3f4Gydo7LI/KPEpbvr7rb9nCMjjYoDWv4rFRk3G3sE/wNzsl9Dxoj+O
    n/uCBWi2PzpxP4ESirw/+Ps0Kn641j+0H6aes43TPzCTAbOLGuQ/3cAVRaGJqb+yJ11I5jrSP5B6
    Kr2cxaa/+H5TGiqywr86uTMKvu/KP5kEnRp42tI/WrtkIt6mn7/EXnz39Pu+Pz50a7aahqK/hx5j
    0gN70r9kad+LyDjKPwYGL/qHhsY/LPl68fZQj7+48Nvmq/21P+O+NTsWRra/vpuPueCDw7/gf/mw
    pHynvwrKnKIreLM/INr6mo7Zh7/YEGVY01GiP6yemhtclJa/ZBp5cn+J078YU5P4BLDRv/xtYgdu
    Ubq/sIB9yFMwqj9gAWD1vWJ5v46Mq5d786g//Ba99HyLyj+OHhPQGNbYP1aamKhLb90/tKgNhEnF
    lL/jeGI0LwjPPzNyiOQaYMC/vkjcMNcy079+KJBG39XeP6DVmmcAD84/C8QKFvComT9xBqmhXdvF
    P0TQ3+VdGdC/aoGuWuY64L/mpdQIfpHeP9hEjdkYJbU/WOX3apMjmz9+7Vpe2Pm6PyoObUYq3dC/
    7GtJHB5T078QuUeYBxu1PywdxHeUR72/OrNGz3PkpT/gZNvnutx+P94yd0gbk7O/TDSyAV9n5L9D
    6m8zU4jIv5S+zCm7gNe///Tj5C0VtD8MyWCIoQS7vyCITL2o+HG/2KXetGc6wj/jxKKv3xLYP4BB
    BmVhwdM/IPaANb2lQ79CcxJq493IPwDL9hHz3cC/cNE99egXv78k6tI+bN3TP1x3FT87AM0/EJVM
    Hquwoj8YB6rx99vFP9iiJWu3LcC/witzSG8W4L/MyTiYJavSPwCWYLxULLO/jn4KQ3l9qz/I+nUU
    osOmP57MZFb7a8a/QQ8Rr0OD6b/GX4wqRIC3P9JMBo+zS9m/EosvwqOSsz+EI4smaBu7v6C7n+uq
    77y/K9ywRiwO8r9ICsc92LTAv5GivB0cTua/VFu7nVjJvD/QwcxG6XnOv3nNDbJnaaq/oN3DsY3O
    ur/8xkrca1fYPwAaRA9vxqw/FblYz2HLkj9QKX5Xf7W4P/C7JZhD58G/KG9OPbel2L85lY0AnRLR
    PywGtGiC+cG/Sm+Z7fRTqj+wkEEX/1mQPxwe5mMWGsC/2p6oZ/pk6b86xTpcOtHHP7CQvOWxndq/
    5A7xXGaqtD9QhvMjvCy6v0rRHsG93MC/m9JEH/h38780QhvgiTevP9eEseP+hue/iC3i2XF5vD8A
    4kX5ykrPv1Ci/zO7Hr6/YCkVksk0+b/Yeaac+q+6v2u1eGK9efC/C8dJHfKjwj8acJTR1dLXv0yP
    wBCTzbW/CttmZV8+2D9Ah2oY++rZP6xiYrx8leU/kkNQSgq/wb+aJ9B43WrEP/KTGMI8XaI/hEcc
    KwhcuD9sbg+ACdbRP0wMUlQNod0/RwlNZoe8ub9SAhTDKOyzPzAWv+jm1Kk/IJPIhs4Enb9EMc5z
    iMzEP9dT+6a5j9U/oIBcop2lsb+Ip+UXCmClPwyx/jLgH6w/qFW0Nm4+tr/IKVwcCmGgv12+G/5A
    Tsg/GdVRz7QSob8ARDq2lghhv11mXF5Q7LU/aj18RGRY1r/q3uXLhj3Kv1i2D4XTXa2/MLrW15So
    cL/exKx65ty7vyW70Ev7T78/IOhtaNNGtz+KiOLpkE7fP2jAhForQ9o/Ia5iukF4vb+kv9Jhc2uw
    P543qqPeoqm/2V75gJT80L8wSUpTWa7YPylHMfAS2Mc/3dansjSwsL9YzsOqS/yQv4h0HwIA3Ki/
    bKYwi5lz2L84rAPd8ufbP0J0ATtzs8c/6L6TpJf9sL+gQx+gluKBv2AxTB8I37m/iPmm3Wbiw78E
    LVCwawKLP9DogK6+Rbc/2OgWa56ed78wv9l6Ce6Bv4BrLnOSA2S/8yvvoXBo4r+RJjW9v5fDv0b9
    PV/6P9G/SD3hzQh5iz8Eq3eA+YzHvwrmu+JgRrA/oDsw66NAm7/Ac+WEMovhPw5FKVZ9qck/qGW5
    LCzKub/gGcfLBH1zv6cqaXr7XsC/b2lPG0Ve1r+gvNEGDA3iPyDeWE9ZQXS/JH3QKF5atr+wl0nS
    zCC2v3MKxTfr0Mu/qSbvQiVN5b/Y9jzkxoXnPwAAY7e2c2y/emVEdPpVvr8xDC8G/BrAv3qsMcA3
    wtG/lVUMPJgY4L8CBp00FPfHP1ymVHLYQLu/5M/gb8QOq7/cVp3vA6C/v6XQDbObM7K/OhVh1tKR
    8L82gSaRePmvvwmdwLyi6eK/mKZ/6dv5mD95/HmB/wPVv3DX70nZdXU/cN+k+0jYur/mF4bIPqTg
    PwAX3QKrMla/dyw24EYTtb9odjxNM+Oyv/A8CaxU98C/uBGUGIHsw7+6zhZ4xTLaP/xZh8RpvMa/
    YyMFqQHLsr8I758IpC6+v4uNikAqSMO/4lUZk9jW6b8G/2AGbXHaP26eWjaHEdu/XJdMZuWHpb8M
    /Jjb32fRv4xZuYLZvsS/bapwVTIt9r/+W1La50TOP9cDb63GZui/YAagcAL4dT/gWSS+IwTbv7P2
    DfFcBLy/6XOD2QL0+r8g+Vxub3aOP5grWgkvpPC/NscUn7Puqz/0XmNzSO/gv/8Hyzw64Ke/mGRO
    sJJo27/ty3jcbOPgP6/4g5JX69C/Au0rBKfFq7+29eD24dXGv3vXxJkir8G/npl7gFdC5r/1TPQj
    TzvZP4YaGQovjt+/tYP2a2H3l78C70rdF4zRvxp1vfMVFr+/iXq6v6iS879SL54b1kHUP1xig/xE
    ZOm/Lo4mab+khT9t3VbozHPav0bQfiGVj7+/Rn/dv299/L+i69Gh/HDKPzW2SZPDDvK/gg+ieTTe
    qD/fxQZ1wBHivwTPEQuhzry/1Z72gWIIAcDWXgsnYpioP02ord8UV/a/Szf/UsxYtj9dGdVclJrl
    vwzd1pszy7S/hO/bFfMNsD8/z03kakrkP+Q4j8MnNN4/Z5AnZ3f9yr8ggZSiMxmvvxBO/u/grZg/
    GLrMmnq9yb/kFfqssmfhP4yQEuxaINM/wW4LKdfAxr/FwK4eyx7Av8BKI/P46J4/IG3kQ7Z41r8G
    fTcuzSnaPw40LLJIJcQ/22C3Pv2Vwb/AKIun1VnFvwRRtgTX7qg/Ip4WsMWz3r/tJn423QfIP9gZ
    la14aaK/B3mMDxPrtr/Mdj7d1ULNv1cOFfoofbc/ZodMoCz16L+cii18ZLWCvyANwrs/SdS/o3lY
    zwiNrL+VNuex71vWv7vYF4fhWsA/UoVNFa5HzL+ug/ZRTJnnP8DpgKiFdsw/XhDG+82hyb+Euyhx
    LjHEv0IOnqLnUq2/7396Q2my4b9itCFEC0/oPxIVfFp1HrY/UlheF4QJyL+QNkA5aCTMv1Ydhokp
    S7a/CJf39jmh5r8A7UgV8e/lPwDxEepWkFe/penF2Ejvw79yMtgRlOPOv+3Van+p0LS/C7aCL+vW
    5r9YJtd7n2bTP2zbp+ghB8u/vVciCju4sr/GwsdxRUnSvyRrDTnBp5Q/GShTOOmn8b9+8if74AGt
    P26og3rOQuK/K67kfqFeor9lGQn6fpfcv9qBqXcN3LE/KM/ZFawB2r+ad3o5tinpP1A5o1kHApm/
    DR0q+VJYyL8mbrcvmwHQvx7IrgIRkL6/vnuxClVt6L/cQCI4htTrP6BqfPxUDcW/ZnWd2X7xyb+t
    YIZsMkzVv9wxnf9mtsa/IjEcslS/8r9zyb0EvbfrPwZrw5kHS9W/7Dh8nmYcyL/j9fKToxDbvwEj
    uetvxsi/saP1Mc7t9r+ydNi7iJrbP0zIL8D9GeW/Qt1DHHf5tb+FVGefUn7gvzRYGQBdj7G/OAWv
    KQIf+78nszgq9anBP0ahvWwgGO+/gcOtfQ+OmL886Z+npT3kv+B0f3j5dXs/kkG5qTig4r96Qsp1
    mPDnPztPmpouyNK/u9c6TTrAxL8jcZ63AyvWv9gdrHITC8G/bh6u4H7Y67/8uSJa5ZTlP2kPzLi4
    CuC/q1h8ZnCpwr/s0ZvA51LcvwzXwhNcScG/OdNw8Piv+L9IsmNaKsPjP9TxzxZXAeu/upcddCr0
    vL8dUKWHZcDjv4drZKwwBMK/mDk9V+onA8DcPawo9RjaP9d/zdghsfW/olmNAWhipL/wZJ97kN/q
    v4g0rvUIurm/EYSThyPXAsCJ74C5f13IP8Phy+9oJfe/2EkBsTBwYD83fWAT6C/rv91/SQ7YSqa/
    TOB+Q8UQ7b8V4FPsTWLnP7oq3c5N4+K/Xu6sU1sbwL/qKsfEtI3dv1HsDukVfsK/2lwISbkf9L/H
    BBOAm3rjP798WotONuu/2Nzc0lROuL+iY5pOZW/iv97EV5eVscC/vkSPxTxn/b+TS1sBnjrgP0Cv
    OrM7CPO/0v10lyfSrL+zvXDnMYfnv67aJbtlsL+/1mLW8FtiA8Cx1j7b+CLYP+iRIrisqfi/avat
    GRschr/la7kgaovsv51LqnWKy7u/5hV02K2pBcCjuz4HEJvLPxYXfbutUPy/oKpbtLm4nj9j6zp6
    Ylzvv0RGEfsK8bO/UM1mkbAl07+1DAjQqbzqP7BapmYV98w/4pQPZmPt0b+91r7Wm2jTv/hTIEGw
    a5Y/f7GKWKNb4r/AqIU5/KLnPyjTeZ9eVqQ/XCdyY/Cwz78fW2G6AhTYv1yyaeW8sJ4/5j0Bqzic
    6b9UhKY7khXjPyJvnvf/7sK/aIKKOn96yr+UklIUKVrcv+RBc2R8oqo/gCoFjBRd8L8frzXhi3XZ
    P6gNiBxl7te/UxvBbzSGxL+j0Ft2pszgv21DKvyb6bY/9jB3l2P79L+1revutW3JP7Yjzu0Go+S/
    BITqxxqpvr+SbV7ePFbkv0SiPvDwGcA/6Vgg3LdD47/e+8lPk67tP6CcVEVPeaG/Wr9XfU0+0b9/
    rVZYiR3avxPVmFtIr6i/WiLooZ9k7b+niaxCNBPsP3aTuoqWU8u/t0hNkF+Fz78+q08qXxHfvyxU
    Va4rC6y/qFV6cLP+8r8gJIwPd/3nP6iAWshL9Nm/FiYsF5Viyr/KHzAbINThvx6pXrdAA6K/Gw4U
    qpjG9r/5oeX3WDngPxyx94c59eS/IirYcuH3wr/96MlIkZrkvzB28UlItZI/BpguJ7B4+7/Kb0yK
    6WrRP44jC9rIRu6/hrHOTU+nub9vRlaOwVDovybD3JX9CLE/nFQUTHzP67/o4VTaMxfvP4FH/3oE
    5dO/S0Nq/4xF0L91z2bzoI7gv7qElehN6Lm/wLGcVLrP878+db3jYfrtP5ZnxSpIfuC/mOuah01h
    zr9YZqEDAKnjv1BUzXvGSL2/H57Y5apk+r+At6nGWmrqP4NG9LqSjui/od50hid/yb+hOCh54Sbn
    v5t22gxpzbm/QMgQ98wOAMDeW7jAr4/iP7Tx03SPGfG/hCTlcWxUwb+puVWBJrzqv8u0TjOLSae/
    RnT14JIaAsBeJDkGaYLVP2Q+zxJaZvW/OSxnLO7ntL8Xka//7Ortv3jDRQd0a4I/lDTJNOoi8r8e
    teZo3Z/uP2ZAJi1IfeO/brDqnbrhzL+a3B/25i7kvwe/X1i5XsC/yQz9jpd8+L/a8r468BrsP395
    1Oh9huu/gkWq5nrAyb859lP4WunnvzOwZS3/VcC/ujh6VO2PAMBDeuobu3voP7pf5/AE8PK/fEZ1
    ZficxL9zeqjwRqXsvwXZx560vL2/m1qwbjSSBMA635CH9nTiP0E1Y3RyZvi/ZhkQvOLdur8ZYn44
    UZbwv8KnDSdlxLS/w/MZ6u9lBsBjkfrzVdTXP4wdX1R1/vu/yAzjY6Mlrb+e3EFUlN7xv3xKM4AN
    LaO/6PdzkaEy978XubWJIBnuP5R94BCoSu2/TbgAWNZgyL+WGPOUz+znvxbHVx5nDsO/zsJCiYCj
    /b8MLPaAjHLqP+3e89MREfO/qXgdL3dHxL8spmpBouDrv2DXO2TRnsG/Y1LWa7TwAsCkVbT5vY/m
    P7c2NxalPfi/47mB9a9Tvr+KqJK7x0bwv3W6Eknh5L+/FtAKCq/OBsCkqsNGZNXhP+kgOYJ8UP2/
    6GguURiisr8+qu6sU3Xyvw6X0smSarq/qhag7uMwCcAeS1qluxrZPwqGmEPBkADAiRCuUp0Vn79i
    fQrt/PHzvwHzv9Oz2bK/
fit:
  stations: 0
  terms: 0
  rank: 0
  condition: 0
  residuals_before:
    points: 0
    x:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
    y:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
    z:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
    d:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
  residuals_after:
    points: 0
    x:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
    y:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
    z:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
    d:
      mean: 0
      std: 0
      min: 0
      max: 0
      rms: 0
      p95: 0
