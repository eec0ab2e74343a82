#!/usr/bin/env bash
# make_security.sh: the DDS Security material of the pipeline, with openssl.
#
#   deploy/security/make_security.sh OUTDIR [--domain-range MIN-MAX] [--days N]
#       [--rtps-protection NONE|SIGN|ENCRYPT] [--org NAME] [--dds-dir DIR]
#       [--robot-ip IP --laptop-ip IP] [--install-dir DIR]
#       [--with-bench-identity] [--quiet]
#
# Makes in OUTDIR (see deploy/security/README.md):
#   ca/ca.cert.pem, ca/ca.key.pem     one ECDSA prime256v1 CA: identity CA
#                                     (PKI-DH) and permissions CA (signs the
#                                     governance and permissions documents)
#   identities/NAME/cert.pem, key.pem one identity per process: agent,
#                                     slam_server, map_server, viewer, planner
#   governance.xml  -> governance.p7s  signed (openssl smime -sign -text)
#   permissions.xml -> permissions.p7s a <grant> per process, default DENY
#   secure_one_host.xml   profiles rgbd_secure_{agent,slam_server,map_server,
#                         viewer,planner}: the transports of
#                         deploy/dds/one_host.xml + the security properties
#   secure_wifi.xml       the same five profiles, transports and peers of
#                         deploy/dds/wifi.xml's "rgbd_wifi" profile
# --domain-range: the domain ids the governance and permissions cover
#     (default 0-232, every id the executables accept).
# --rtps-protection: whole-message protection on top of the per-topic rules
#     (default SIGN; README "Cost").
# --dds-dir: where one_host.xml and wifi.xml are (default ../dds beside this
#     script).
# --robot-ip, --laptop-ip: put these addresses in place of wifi.xml's
#     ROBOT_IP and LAPTOP_IP placeholders in secure_wifi.xml.
# --install-dir: the folder the material will be copied to on the hosts
#     (e.g. /etc/rgbd/security): the profiles' file: URIs name it instead of
#     OUTDIR. Default: OUTDIR.
# --with-bench-identity: also a "bench" identity allowed every topic and
#     secure_bench_one_host.xml whose profile is named rgbd_one_host, for
#     tools that hard-code that profile (tests/benchmarks). Never deploy it.
# Idempotent: a second run keeps the CA, keys and certificates that are still
# valid, re-signs a document only when its text changed, and rewrites a
# profile file only when its content changed. Delete OUTDIR/ca to start over
# (every certificate and document is then remade).
set -euo pipefail

prog=make_security
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; }
die() { echo "$prog: $*" >&2; exit 1; }

outdir=""
domain_min=0
domain_max=232
days=3650
rtps_protection=SIGN
org="RGBD-SLAM"
dds_dir="${here}/../dds"
bench=0
quiet=0
robot_ip=""
laptop_ip=""
install_dir=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --domain-range)
      [[ "${2:-}" =~ ^([0-9]+)-([0-9]+)$ ]] || die "--domain-range MIN-MAX (e.g. 0-232)"
      domain_min=$((10#${BASH_REMATCH[1]})); domain_max=$((10#${BASH_REMATCH[2]}))
      ((domain_min <= domain_max && domain_max <= 232)) || die "--domain-range: need MIN <= MAX <= 232"
      shift 2 ;;
    --days) [[ "${2:-}" =~ ^[0-9]+$ && "$2" -gt 0 ]] || die "--days N"; days=$2; shift 2 ;;
    --rtps-protection)
      case "${2:-}" in NONE|SIGN|ENCRYPT) rtps_protection=$2 ;; *) die "--rtps-protection NONE|SIGN|ENCRYPT" ;; esac
      shift 2 ;;
    --org) [[ -n "${2:-}" && "$2" =~ ^[A-Za-z0-9._\ -]+$ ]] || die "--org: letters, digits, . _ - and spaces"
      org=$2; shift 2 ;;
    --dds-dir) dds_dir=${2:?--dds-dir needs a folder}; shift 2 ;;
    --robot-ip|--laptop-ip)
      [[ "${2:-}" =~ ^[0-9]{1,3}(\.[0-9]{1,3}){3}$ ]] || die "$1 needs an IPv4 address"
      if [[ "$1" == --robot-ip ]]; then robot_ip=$2; else laptop_ip=$2; fi
      shift 2 ;;
    --install-dir)
      [[ "${2:-}" == /* && "$2" != *[\ \<\>\&\"\']* ]] || die "--install-dir: an absolute path without spaces or XML specials"
      install_dir=${2%/}; shift 2 ;;
    --with-bench-identity) bench=1; shift ;;
    --quiet) quiet=1; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "$prog: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    *) [[ -z "$outdir" ]] || die "one OUTDIR only"; outdir=$1; shift ;;
  esac
done
[[ -n "$outdir" ]] || { usage >&2; exit 2; }
command -v openssl >/dev/null || die "openssl not found (apt-get install openssl)"
[[ -d "$dds_dir" ]] || die "no folder $dds_dir (--dds-dir)"
dds_dir="$(cd "$dds_dir" && pwd)"
one_host_xml="${dds_dir}/one_host.xml"
wifi_xml="${dds_dir}/wifi.xml"
[[ -f "$one_host_xml" ]] || die "no $one_host_xml (--dds-dir)"
[[ -f "$wifi_xml" ]] || die "no $wifi_xml (--dds-dir)"

mkdir -p "$outdir"
outdir="$(cd "$outdir" && pwd)"
[[ "$outdir" != *[\ \<\>\&\"\']* ]] || die "OUTDIR: no spaces or XML specials in its path"
root="${install_dir:-$outdir}"   # what the profiles' file: URIs name
umask 077   # keys, and nothing in OUTDIR for other users to rewrite
mkdir -p "$outdir/ca" "$outdir/identities"
say() { ((quiet)) || echo "$prog: $*"; }

# --- Who may do what: the topics of common/dds/topics.hpp, per process -------
processes=(agent slam_server map_server viewer planner)
declare -A publish subscribe
publish[agent]="rgbd/frames rgbd/end_of_stream agent/status"
subscribe[agent]="rgbd/frame_ack"
publish[slam_server]="rgbd/frame_ack slam/pose slam/keyframes slam/keyframe_previews slam/graph slam/status"
subscribe[slam_server]="rgbd/frames rgbd/end_of_stream"
publish[map_server]="map/reply map/status map/updates"
subscribe[map_server]="slam/keyframes slam/graph map/request"
publish[viewer]=""
subscribe[viewer]="slam/pose slam/keyframes slam/keyframe_previews slam/graph slam/status map/updates agent/status map/status"
publish[planner]="map/request"
subscribe[planner]="map/reply map/status map/updates"
identities=("${processes[@]}")
if ((bench)); then
  identities+=(bench)
  all_topics="rgbd/frames rgbd/end_of_stream rgbd/frame_ack slam/pose slam/keyframes slam/keyframe_previews slam/graph"
  all_topics+=" agent/status slam/status map/status map/request map/reply map/updates"
  publish[bench]=$all_topics
  subscribe[bench]=$all_topics
fi

# --- CA -----------------------------------------------------------------------
ca_key="$outdir/ca/ca.key.pem"
ca_cert="$outdir/ca/ca.cert.pem"
ext_file="$outdir/ca/extensions.cnf"
cat > "$ext_file" <<'EOF'
[ca_ext]
basicConstraints = critical, CA:true
# digitalSignature: the CA also signs the governance and permissions (S/MIME).
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
[identity_ext]
basicConstraints = critical, CA:false
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF
if [[ ! -s "$ca_key" || ! -s "$ca_cert" ]] || ! openssl x509 -in "$ca_cert" -noout -checkend 86400 >/dev/null 2>&1; then
  say "new CA in $outdir/ca"
  openssl ecparam -name prime256v1 -genkey -noout -out "$ca_key.tmp" 2>/dev/null
  openssl req -new -x509 -sha256 -days "$days" -key "$ca_key.tmp" -out "$ca_cert.tmp" \
    -subj "/O=${org}/CN=${org} DDS CA" -config "$ext_file" -extensions ca_ext 2>/dev/null ||
    die "openssl req (CA) failed"
  mv "$ca_key.tmp" "$ca_key"
  mv "$ca_cert.tmp" "$ca_cert"
  rm -f "$outdir/ca/serial"
fi

# --- Identities -----------------------------------------------------------------
pubkey_of_cert() { openssl x509 -in "$1" -noout -pubkey 2>/dev/null; }
pubkey_of_key() { openssl pkey -in "$1" -pubout 2>/dev/null; }
identity_ok() {  # cert key: signed by our CA, key matches, valid for a day more
  [[ -s "$1" && -s "$2" ]] &&
    openssl verify -CAfile "$ca_cert" "$1" >/dev/null 2>&1 &&
    openssl x509 -in "$1" -noout -checkend 86400 >/dev/null 2>&1 &&
    [[ "$(pubkey_of_cert "$1")" == "$(pubkey_of_key "$2")" ]]
}
declare -A subject
for name in "${identities[@]}"; do
  dir="$outdir/identities/$name"
  mkdir -p "$dir"
  cert="$dir/cert.pem"
  key="$dir/key.pem"
  if ! identity_ok "$cert" "$key"; then
    say "new identity '$name'"
    openssl ecparam -name prime256v1 -genkey -noout -out "$key.tmp" 2>/dev/null
    openssl req -new -sha256 -key "$key.tmp" -subj "/O=${org}/CN=${name}" -config "$ext_file" \
      -out "$dir/cert.csr" 2>/dev/null || die "openssl req ($name) failed"
    openssl x509 -req -sha256 -days "$days" -in "$dir/cert.csr" -CA "$ca_cert" -CAkey "$ca_key" \
      -CAserial "$outdir/ca/serial" -CAcreateserial -extfile "$ext_file" -extensions identity_ext \
      -out "$cert.tmp" 2>/dev/null || die "openssl x509 -req ($name) failed"
    rm -f "$dir/cert.csr"
    mv "$key.tmp" "$key"
    mv "$cert.tmp" "$cert"
  fi
  # The grant's subject_name, exactly as Fast DDS prints the certificate's
  # subject (X509_NAME_print_ex, RFC 2253: CN first; compared RDN by RDN).
  s="$(openssl x509 -in "$cert" -noout -subject -nameopt RFC2253)"
  subject[$name]="${s#subject=}"
done

# --- Governance and permissions -------------------------------------------------
xml_escape() { sed -e 's/&/\&amp;/g' -e 's/</\&lt;/g' -e 's/>/\&gt;/g'; }
domains_xml() {
  local indent=$1
  printf '%s<domains>\n%s  <id_range>\n%s    <min>%d</min>\n%s    <max>%d</max>\n%s  </id_range>\n%s</domains>\n' \
    "$indent" "$indent" "$indent" "$domain_min" "$indent" "$domain_max" "$indent" "$indent"
}
topic_rule() {  # expression data_protection metadata_protection
  cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$3</metadata_protection_kind>
          <data_protection_kind>$2</data_protection_kind>
        </topic_rule>
EOF
}
make_governance() {
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by deploy/security/make_security.sh: domain governance of the
     RGB-D SLAM pipeline. Rules apply in order; the first matching topic rule
     wins. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
$(domains_xml "      ")
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>${rtps_protection}</rtps_protection_kind>
      <topic_access_rules>
        <!-- Frames and their acks, and the map: encrypted. -->
$(topic_rule 'rgbd/*' ENCRYPT ENCRYPT)
$(topic_rule 'map/*' ENCRYPT ENCRYPT)
        <!-- Poses, keyframes (images) and the graph: where the robot is and
             what it saw, encrypted too. -->
$(topic_rule 'slam/*' ENCRYPT ENCRYPT)
        <!-- The rest (agent/status: counters only, and any topic added
             later): signed, not encrypted: it cannot be forged or altered,
             and access control still applies. -->
$(topic_rule '*' SIGN SIGN)
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
}
topics_xml() {  # element topics...
  local element=$1
  shift
  (($# > 0)) || return 0
  echo "        <$element>"
  echo "          <topics>"
  local t
  for t in "$@"; do echo "            <topic>$t</topic>"; done
  echo "          </topics>"
  echo "        </$element>"
}
# Grants are valid as long as the CA (a day of slack before: Fast DDS reads
# the dates as local time).
ca_start="$(openssl x509 -in "$ca_cert" -noout -startdate)"
ca_end="$(openssl x509 -in "$ca_cert" -noout -enddate)"
not_before="$(date -u -d "${ca_start#notBefore=} - 1 day" +%Y-%m-%dT%H:%M:%S)"
not_after="$(date -u -d "${ca_end#notAfter=}" +%Y-%m-%dT%H:%M:%S)"
make_permissions() {
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by deploy/security/make_security.sh: one grant per process,
     exactly the topics it writes (publish) and reads (subscribe); anything
     else is denied. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
EOF
  local name
  for name in "${identities[@]}"; do
    # shellcheck disable=SC2086  # word splitting of the topic lists is wanted
    cat <<EOF
    <grant name="${name}_grant">
      <subject_name>$(printf '%s' "${subject[$name]}" | xml_escape)</subject_name>
      <validity>
        <not_before>${not_before}</not_before>
        <not_after>${not_after}</not_after>
      </validity>
      <allow_rule>
$(domains_xml "        ")
$(topics_xml publish ${publish[$name]})
$(topics_xml subscribe ${subscribe[$name]})
      </allow_rule>
      <default>DENY</default>
    </grant>
EOF
  done
  echo "  </permissions>"
  echo "</dds>"
}
# Writes FILE from stdin only when the content differs; returns 0 if it did.
write_if_changed() {
  local file=$1 tmp
  tmp="$(mktemp "$file.XXXXXX")"
  cat > "$tmp"
  chmod 644 "$tmp"
  if [[ -f "$file" ]] && cmp -s "$tmp" "$file"; then
    rm -f "$tmp"
    return 1
  fi
  mv "$tmp" "$file"
  return 0
}
sign_document() {  # base: base.xml -> base.p7s, signed by the CA
  local xml="$outdir/$1.xml" p7s="$outdir/$1.p7s" changed=0
  if write_if_changed "$xml"; then changed=1; fi
  if ((changed)) || [[ ! -s "$p7s" ]] ||
      ! openssl smime -verify -in "$p7s" -text -CAfile "$ca_cert" -out /dev/null >/dev/null 2>&1; then
    say "signing $1.xml"
    openssl smime -sign -in "$xml" -text -out "$p7s.tmp" -signer "$ca_cert" -inkey "$ca_key" ||
      die "openssl smime -sign ($1) failed"
    chmod 644 "$p7s.tmp"
    mv "$p7s.tmp" "$p7s"
  fi
}
make_governance | sign_document governance
make_permissions | sign_document permissions

# --- Participant profiles -------------------------------------------------------------
# Copied from the plain profiles, so that a secure run uses the same
# transports: the <transport_descriptors> block (ids prefixed "secure_", so a
# process may load both files) and the <rtps> body of one participant
# profile, less its <name>. The plain files keep one tag per line.
transports_of() {  # file
  awk '/<transport_descriptors>/ { on = 1 } on { print } /<\/transport_descriptors>/ { on = 0 }' "$1" |
    sed 's|<transport_id>\([^<]*\)</transport_id>|<transport_id>secure_\1</transport_id>|'
}
rtps_body_of() {  # file profile
  awk -v p="$2" '
    index($0, "profile_name=\"" p "\"") { in_p = 1; next }
    in_p && /<\/participant>/ { exit }
    in_p && /<rtps>/ { in_r = 1; next }
    in_p && /<\/rtps>/ { in_r = 0; next }
    in_r && /<name>/ { next }
    in_r { print }' "$1" |
    sed 's|<transport_id>\([^<]*\)</transport_id>|<transport_id>secure_\1</transport_id>|'
}
property() { printf '            <property><name>%s</name><value>%s</value></property>\n' "$1" "$2"; }
participant_xml() {  # profile identity rtps_body
  local profile=$1 name=$2 body=$3 dir="$root/identities/$2"
  cat <<EOF
    <participant profile_name="${profile}">
      <rtps>
        <name>${profile}</name>
${body}
        <propertiesPolicy>
          <properties>
$(property dds.sec.auth.plugin builtin.PKI-DH)
$(property dds.sec.auth.builtin.PKI-DH.identity_ca "file://${root}/ca/ca.cert.pem")
$(property dds.sec.auth.builtin.PKI-DH.identity_certificate "file://${dir}/cert.pem")
$(property dds.sec.auth.builtin.PKI-DH.private_key "file://${dir}/key.pem")
$(property dds.sec.access.plugin builtin.Access-Permissions)
$(property dds.sec.access.builtin.Access-Permissions.permissions_ca "file://${root}/ca/ca.cert.pem")
$(property dds.sec.access.builtin.Access-Permissions.governance "file://${root}/governance.p7s")
$(property dds.sec.access.builtin.Access-Permissions.permissions "file://${root}/permissions.p7s")
$(property dds.sec.crypto.plugin builtin.AES-GCM-GMAC)
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
EOF
}
profiles_file() {  # source_xml source_profile title [profile=identity ...]
  local src=$1 src_profile=$2 title=$3 transports body pair
  shift 3
  transports="$(transports_of "$src")"
  body="$(rtps_body_of "$src" "$src_profile")"
  [[ -n "$transports" && -n "$body" ]] ||
    die "cannot read the transports of profile '$src_profile' in $src"
  cat <<EOF
<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Generated by deploy/security/make_security.sh from ${src}
  (profile "${src_profile}"): ${title}.
  Same transports, plus DDS Security: authentication (PKI-DH), access control
  (Access-Permissions: ${root}/permissions.p7s, governance.p7s) and
  encryption (AES-GCM-GMAC). One profile per process identity. Regenerate
  instead of editing; do not commit (it names this machine's paths).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
${transports}

EOF
  for pair in "$@"; do
    participant_xml "${pair%%=*}" "${pair#*=}" "$body"
  done
  echo "  </profiles>"
  echo "</dds>"
}
pairs=()
for name in "${processes[@]}"; do pairs+=("rgbd_secure_${name}=${name}"); done
if profiles_file "$one_host_xml" rgbd_one_host "every process on this host" "${pairs[@]}" |
    write_if_changed "$outdir/secure_one_host.xml"; then
  say "wrote secure_one_host.xml"
fi
wifi_peers() {
  sed -e "${robot_ip:+s/ROBOT_IP/${robot_ip}/g}" -e "${laptop_ip:+s/LAPTOP_IP/${laptop_ip}/g}"
}
if profiles_file "$wifi_xml" rgbd_wifi "robot and laptop over WiFi, unicast discovery" "${pairs[@]}" |
    wifi_peers | write_if_changed "$outdir/secure_wifi.xml"; then
  say "wrote secure_wifi.xml"
fi
if grep -q 'ROBOT_IP\|LAPTOP_IP' "$outdir/secure_wifi.xml"; then
  say "note: secure_wifi.xml still has placeholders ROBOT_IP/LAPTOP_IP (--robot-ip, --laptop-ip)"
fi
if ((bench)); then
  if profiles_file "$one_host_xml" rgbd_one_host "benchmarks only: one identity allowed everything" \
      rgbd_one_host=bench | write_if_changed "$outdir/secure_bench_one_host.xml"; then
    say "wrote secure_bench_one_host.xml (benchmarks only)"
  fi
else
  rm -f "$outdir/secure_bench_one_host.xml"
fi
say "ready: $outdir (profiles rgbd_secure_{$(IFS=,; echo "${processes[*]}")} in secure_one_host.xml, secure_wifi.xml)"
