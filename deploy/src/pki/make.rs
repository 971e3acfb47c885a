//! Making and checking a fleet's certificates.

use std::io::Write;
use std::net::IpAddr;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

use anyhow::{Context, Result, bail};
use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DistinguishedName, DnType,
    ExtendedKeyUsagePurpose, IsCa, KeyPair, KeyUsagePurpose,
};

use manyhands_fleet_bus::TlsFiles;
use manyhands_fleet_bus::security::read_cert;
use manyhands_shared::keys::agent_process;

use super::{MASTER, OPERATOR, SUPERVISOR};

/// A process of the fleet that gets a certificate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    /// Its name: the certificate's common name and the files' stem.
    pub name: String,
    /// The addresses it listens on (a server certificate), if any.
    pub listens_on: Vec<IpAddr>,
}

/// Every identity of a fleet whose master listens on `master_ips` and whose robots
/// are `robots`.
pub fn identities(master_ips: &[IpAddr], robots: &[String]) -> Vec<Identity> {
    let mut v = vec![
        Identity {
            name: MASTER.into(),
            listens_on: master_ips.to_vec(),
        },
        Identity {
            name: OPERATOR.into(),
            listens_on: vec![],
        },
        Identity {
            name: SUPERVISOR.into(),
            listens_on: vec![],
        },
    ];
    v.extend(robots.iter().map(|r| Identity {
        name: agent_process(r),
        listens_on: vec![],
    }));
    v
}

/// How long the certificates of a run are valid.
pub const VALID_DAYS: i64 = 30;

fn write_file(path: &Path, text: &str, private: bool) -> Result<()> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .truncate(true)
        .mode(if private { 0o600 } else { 0o644 })
        .open(&tmp)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

fn validity(p: &mut CertificateParams) {
    let now = time_now();
    // An hour back, for clocks a little apart across hosts.
    p.not_before = now - time::Duration::hours(1);
    p.not_after = now + time::Duration::days(VALID_DAYS);
}

fn time_now() -> time::OffsetDateTime {
    time::OffsetDateTime::now_utc()
}

/// Makes a certificate authority for fleet `fleet` and every identity's certificate
/// and key in `dir` (created; keys mode 0600).
pub fn make_dir(dir: &Path, fleet: &str, who: &[Identity]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut ca = CertificateParams::new(Vec::<String>::new())?;
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, format!("manyhands fleet {fleet} CA"));
    ca.distinguished_name = dn;
    validity(&mut ca);
    let ca_key = KeyPair::generate()?;
    let issuer = CertifiedIssuer::self_signed(ca, ca_key)?;
    write_file(&dir.join("ca.pem"), &issuer.pem(), false)?;
    // The CA's key is not kept: no further certificate is signed for this run.
    for id in who {
        let sans: Vec<String> = id.listens_on.iter().map(|ip| ip.to_string()).collect();
        let mut p = CertificateParams::new(sans)?;
        let mut dn = DistinguishedName::new();
        dn.push(DnType::CommonName, id.name.clone());
        p.distinguished_name = dn;
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = if id.listens_on.is_empty() {
            vec![ExtendedKeyUsagePurpose::ClientAuth]
        } else {
            vec![
                ExtendedKeyUsagePurpose::ServerAuth,
                ExtendedKeyUsagePurpose::ClientAuth,
            ]
        };
        validity(&mut p);
        let key = KeyPair::generate()?;
        let cert = p.signed_by(&key, &issuer)?;
        write_file(&dir.join(format!("{}.pem", id.name)), &cert.pem(), false)?;
        write_file(
            &dir.join(format!("{}.key", id.name)),
            &key.serialize_pem(),
            true,
        )?;
    }
    Ok(())
}

/// Checks that `dir` holds a usable certificate and key for every identity: each
/// file readable, valid now, named for its process, the master's valid for the
/// addresses it listens on, keys private. The first problem is the error.
pub fn check_dir(dir: &Path, who: &[Identity]) -> Result<()> {
    if !dir.is_dir() {
        bail!("{}: the pki directory does not exist", dir.display());
    }
    for id in who {
        let files = TlsFiles::in_dir(dir, &id.name);
        files.check(Some(&id.name), None)?;
        for ip in &id.listens_on {
            files.check(Some(&id.name), Some(*ip))?;
        }
    }
    Ok(())
}

/// The robots a pki directory has certificates for (its `agent-ROBOT.pem` files).
pub fn robots_in(dir: &Path) -> Result<Vec<String>> {
    let mut robots: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let robot = name.strip_prefix("agent-")?.strip_suffix(".pem")?;
            Some(robot.to_string())
        })
        .collect();
    robots.sort();
    if robots.is_empty() {
        bail!(
            "{}: no agent-ROBOT.pem certificates (is it a directory `fleet pki make` wrote?)",
            dir.display()
        );
    }
    Ok(robots)
}

/// What a pki directory holds, for people.
pub fn show_dir(dir: &Path) -> Result<String> {
    let mut out = String::new();
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "pem"))
        .collect();
    names.sort();
    let now = time_now().unix_timestamp();
    for p in names {
        let c = read_cert(&p)?;
        let days = (c.not_after_unix_s - now) as f64 / 86_400.0;
        let key = p.with_extension("key");
        let key_note = if key.exists() {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&key)?.permissions().mode() & 0o777;
            format!("key mode {mode:o}")
        } else if c.is_ca {
            "no key kept".into()
        } else {
            "NO KEY".into()
        };
        out.push_str(&format!(
            "{:<28} CN {:<24} {}{} valid {:.1} more days; {key_note}\n",
            p.file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default(),
            c.common_name,
            if c.is_ca { "CA " } else { "" },
            if c.ips.is_empty() {
                String::new()
            } else {
                format!("for {:?}, ", c.ips)
            },
            days
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_made_directory_checks_and_a_wrong_one_says_why() {
        let d = tempfile::tempdir().expect("dir");
        let ips = ["127.0.0.1".parse().expect("ip")];
        let who = identities(&ips, &["lift-1".into()]);
        make_dir(d.path(), "f1", &who).expect("make");
        check_dir(d.path(), &who).expect("check");
        // The master's certificate does not name another address.
        let other = identities(&["10.9.0.1".parse().expect("ip")], &["lift-1".into()]);
        let e = check_dir(d.path(), &other).expect_err("wrong address");
        assert!(e.to_string().contains("not valid for 10.9.0.1"), "{e}");
        // A key others can read is refused.
        use std::os::unix::fs::PermissionsExt;
        let key = d.path().join("agent-lift-1.key");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).expect("chmod");
        let e = check_dir(d.path(), &who).expect_err("open key");
        assert!(e.to_string().contains("readable by others"), "{e}");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).expect("chmod");
        // A certificate under another process's name is refused.
        std::fs::copy(
            d.path().join("operator.pem"),
            d.path().join("agent-lift-1.pem"),
        )
        .expect("swap");
        let e = check_dir(d.path(), &who).expect_err("wrong name");
        assert!(e.to_string().contains("\"operator\"'s"), "{e}");
        // A missing file is named.
        std::fs::remove_file(d.path().join("supervisor.key")).expect("rm");
        let e = check_dir(d.path(), &identities(&ips, &[])).expect_err("missing");
        assert!(e.to_string().contains("supervisor.key"), "{e}");
        assert!(show_dir(d.path()).expect("show").contains("CN master"));
    }
}
